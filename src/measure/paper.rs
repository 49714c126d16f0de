//! The paper's measurement system, once (docs/MATH.md §5): the stereo rig, its cameras, the
//! image and point noise, what counts as a seen plate, and the nine-disk plate. Every default of
//! the rig starts from these: [`crate::measure::camera::Intrinsics::paper`],
//! [`crate::measure::camera::StereoRig::paper`],
//! [`crate::measure::observe::MeasurementSystem::paper`],
//! [`crate::measure::observe::Visibility::default`],
//! [`crate::measure::plate::PlateModel::default`], a scenario's `[camera]` defaults and
//! `rig synth`.
//!
//! Lengths and angles in SI (metres, radians); image quantities in pixels. Each value converts to
//! the unit a user writes (mm, µm, degrees) and back without rounding (see the tests).

/// Distance between the two camera centres, m (524 mm).
pub const BASELINE_M: f64 = 0.524;

/// Distance ahead of the rig at which the two optical axes meet, m: the robot is placed so
/// that its targets stand there ([`crate::measure::placement::facing`]).
pub const FIXATION_DISTANCE_M: f64 = 1.5;

/// Focal length of each lens, m (15 mm).
pub const FOCAL_LENGTH_M: f64 = 0.015;

/// Side of a (square) pixel, m (10 µm): with the lens, a focal length of 1500 px.
pub const PIXEL_PITCH_M: f64 = 10e-6;

/// Image width and height, pixels.
pub const IMAGE_SIZE_PX: [u32; 2] = [768, 576];

/// Standard deviation of a disk image centre per image coordinate, pixels.
pub const IMAGE_NOISE_PX: f64 = 0.1;

/// Standard deviation of a point per coordinate when points are measured directly (without a
/// camera), m (0.1 mm).
pub const POINT_NOISE_M: f64 = 1e-4;

/// Largest angle between a disk's normal and its direction to a camera for the disk to be
/// measured, rad (70°). Written as `to_radians` computes it, so that both give the same bits.
pub const MAX_VIEW_ANGLE_RAD: f64 = 70.0 * (std::f64::consts::PI / 180.0);

/// Smallest distance of a disk's image from the image border, pixels.
pub const IMAGE_MARGIN_PX: f64 = 2.0;

/// Fewest measured disks for a plate pose.
pub const MIN_DISKS: usize = 4;

/// Whether the predicted perspective shift of each disk's image centre is removed.
pub const ECCENTRICITY_CORRECTION: bool = true;

/// Rows and columns of the plate's disk grid.
pub const PLATE_ROWS: usize = 3;
pub const PLATE_COLS: usize = 3;

/// Distance between neighbouring disk centres on the plate, m (20 mm).
pub const PLATE_PITCH_M: f64 = 0.020;

/// Diameter of a plate disk, m (8 mm).
pub const DISK_DIAMETER_M: f64 = 0.008;

/// The principal point at the centre of an image of `size_px` pixels (pixel centres at whole
/// coordinates, so the centre of a 768-pixel row is 383.5).
pub fn centred_principal_point_px(size_px: [u32; 2]) -> [f64; 2] {
    [
        (size_px[0] as f64 - 1.0) / 2.0,
        (size_px[1] as f64 - 1.0) / 2.0,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The user-unit defaults are exactly these constants times a power of ten: no default
    /// changes by a bit on its way through a scenario file's unit.
    #[test]
    fn the_user_unit_values_are_exact() {
        assert_eq!(BASELINE_M * 1e3, 524.0);
        assert_eq!(FIXATION_DISTANCE_M * 1e3, 1500.0);
        assert_eq!(FOCAL_LENGTH_M * 1e3, 15.0);
        assert_eq!(PIXEL_PITCH_M * 1e6, 10.0);
        assert_eq!(POINT_NOISE_M * 1e3, 0.1);
        assert_eq!(PLATE_PITCH_M * 1e3, 20.0);
        assert_eq!(DISK_DIAMETER_M * 1e3, 8.0);
        assert_eq!(MAX_VIEW_ANGLE_RAD, 70f64.to_radians());
        assert_eq!(centred_principal_point_px(IMAGE_SIZE_PX), [383.5, 287.5]);
    }
}
