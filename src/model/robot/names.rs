//! The rules for the names of links and joints: what a name may contain (`bad_name`), the
//! names the model reserves (the rig's measurement frame, [`MEASUREMENT_FRAME_LINK`] and
//! [`MEASUREMENT_FRAME_JOINT`]), and the column names of the measurement file that no joint may
//! take ([`is_reserved_name`]); [`Robot::new`](super::Robot::new) applies them. The column
//! lists live here, in the model, so that the model checks names without reading a later stage;
//! [`crate::measure::measurement`] reads and writes the file with them.

/// Name of the root link that
/// [`Robot::in_measurement_frame`](super::Robot::in_measurement_frame) adds; reserved.
pub const MEASUREMENT_FRAME_LINK: &str = "measurement_frame";
/// Name of the fixed joint that
/// [`Robot::in_measurement_frame`](super::Robot::in_measurement_frame) adds; reserved.
pub const MEASUREMENT_FRAME_JOINT: &str = "measurement_frame_mount";

/// Characters a link or joint name may not contain: the measurement file's separator and
/// quote, and the `=` of `--q NAME=VALUE`.
const NAME_FORBIDDEN: [char; 3] = [',', '"', '='];

/// The measurement file's columns every row has.
pub const FIXED_COLUMNS: [&str; 6] = ["group", "sample", "end", "x", "y", "z"];
/// The measurement file's orientation columns (a unit quaternion), all or none.
pub const ORIENTATION_COLUMNS: [&str; 4] = ["qw", "qx", "qy", "qz"];
/// The measurement file's covariance columns (the upper triangle, m²), all or none.
pub const COVARIANCE_COLUMNS: [&str; 6] = [
    "cov_xx_m2",
    "cov_xy_m2",
    "cov_xz_m2",
    "cov_yy_m2",
    "cov_yz_m2",
    "cov_zz_m2",
];

/// The measurement file's gravity columns (gravity in the measurement frame, m/s²), all or
/// none.
pub const GRAVITY_COLUMNS: [&str; 3] = ["gravity_x_mps2", "gravity_y_mps2", "gravity_z_mps2"];

/// The measurement file's payload columns: the mass (kg) a sample was measured under, the link
/// carrying it, and its offset in that link's frame (each `_m` or `_mm`; all three or none).
pub const PAYLOAD_COLUMNS: [&str; 5] = [
    "payload_kg",
    "payload_link",
    "payload_x",
    "payload_y",
    "payload_z",
];

/// Whether `name` is one of the measurement file's own columns (or the `test` group), so that a
/// joint of that name could not be told from it: such joint names are refused where URDFs are
/// read.
pub fn is_reserved_name(name: &str) -> bool {
    name == "test"
        || name == "pose"
        || FIXED_COLUMNS.contains(&name)
        || ORIENTATION_COLUMNS.contains(&name)
        || COVARIANCE_COLUMNS.contains(&name)
        || GRAVITY_COLUMNS.contains(&name)
        || PAYLOAD_COLUMNS.contains(&name)
}

/// What is wrong with a name, or `None`: names are non-empty, have no whitespace at either end
/// and no control characters (the measurement file trims its fields), and none of `,` `"` `=`.
pub(super) fn bad_name(name: &str) -> Option<String> {
    if name.trim() != name {
        return Some("has whitespace at its start or end".to_string());
    }
    if name.chars().any(char::is_control) {
        return Some("contains a control character".to_string());
    }
    if name.starts_with('#') {
        return Some("starts with '#', which starts a comment in the measurement file".to_string());
    }
    NAME_FORBIDDEN
        .iter()
        .find(|c| name.contains(**c))
        .map(|c| format!("contains '{c}', which the measurement file and --q use as a separator"))
}
