//! A measurement file's header read against the robot (docs/guide/measurement-file.md): every
//! column known and named once, its unit from its suffix ([`super::units`]), the optional groups
//! all or none, and the layout the point columns give:
//!
//! * **long**, one row per measured point: `end`, `x`, `y`, `z`;
//! * **wide**, one row per configuration, as tracker software exports it: `END_x`, `END_y`,
//!   `END_z` for each end (each with its unit suffix, `smr1_x_mm`); `group` and `sample` may
//!   then be left out (every row a `pose` sample, numbered by its row). The wide layout carries
//!   positions only: orientations and covariances need the long one.

use std::collections::HashMap;

use super::units::unit_of;
use super::values::POINT_COLUMNS;
use super::{
    COVARIANCE_COLUMNS, FIXED_COLUMNS, GRAVITY_COLUMNS, ORIENTATION_COLUMNS, approach_column,
};
use crate::model::robot::names::PAYLOAD_COLUMNS;
use crate::model::robot::{LinkIndex, Robot};

/// One column: where it is, its header (for messages) and the factor that takes its values to
/// SI.
#[derive(Debug, Clone)]
pub(super) struct Column {
    pub(super) index: usize,
    pub(super) header: String,
    pub(super) to_si: f64,
}

/// Where a row's points are.
pub(super) enum PointColumns {
    /// One point per row: the `end` column and `x`, `y`, `z`.
    Long { end: usize, xyz: [Column; 3] },
    /// One configuration per row: per end, its link and its three coordinates.
    Wide(Vec<(LinkIndex, [Column; 3])>),
}

/// Where each column of a measurement file is, from its header.
pub(super) struct Columns {
    /// `group` and `sample`; the wide layout may leave them out.
    pub(super) group: Option<usize>,
    pub(super) sample: Option<usize>,
    pub(super) points: PointColumns,
    /// One per movable joint, in configuration order.
    pub(super) joints: Vec<Column>,
    /// `qw`, `qx`, `qy`, `qz`, when the file has them.
    pub(super) orientation: Option<[usize; 4]>,
    /// The six `cov_*_m2` columns, when the file has them.
    pub(super) covariance: Option<[usize; 6]>,
    /// The `approach_<joint>` columns, one per movable joint, when the file has them.
    pub(super) approach: Option<Vec<usize>>,
    /// The three `gravity_*_mps2` columns, when the file has them.
    pub(super) gravity: Option<[usize; 3]>,
    /// The payload columns, when the file has them.
    pub(super) payload: Option<PayloadColumns>,
}

/// Where a row's payload is: its mass, its link and (when given) its offset.
#[derive(Debug, Clone)]
pub(super) struct PayloadColumns {
    pub(super) kg: usize,
    pub(super) link: usize,
    pub(super) offset: Option<[Column; 3]>,
}

/// What the header's columns name.
#[derive(Default)]
struct Named {
    /// Plain quantities (`group`, `x`, a joint ...) and their columns.
    column: HashMap<String, Column>,
    /// Wide-layout point columns: (end, axis) and their columns, in header order of the ends.
    wide: Vec<(LinkIndex, [Option<Column>; 3])>,
}

impl Columns {
    /// Checks the header against `robot`: every column known and named once, every fixed column
    /// and joint present, the optional groups all or none. The error is the header message.
    pub(super) fn of(headers: &csv::StringRecord, robot: &Robot) -> Result<Columns, String> {
        let named = Named::of(headers, robot)?;
        let column = &named.column;
        let points = named.points(robot)?;
        let long = matches!(points, PointColumns::Long { .. });
        let joint_names = robot.movable_names();
        let required = ["group", "sample"]
            .iter()
            .filter(|_| long)
            .chain(joint_names.iter());
        for name in required {
            if !column.contains_key(*name) {
                return Err(format!("missing column '{name}'"));
            }
        }
        let index = |names: &[&str]| all_or_none(column, names);
        let orientation = index(&ORIENTATION_COLUMNS).ok_or_else(|| {
            "orientation needs all four columns qw, qx, qy, qz, or none".to_string()
        })?;
        let covariance = index(&COVARIANCE_COLUMNS).ok_or_else(|| {
            "covariance needs all six columns cov_xx_m2, cov_xy_m2, cov_xz_m2, cov_yy_m2, cov_yz_m2, cov_zz_m2, or none".to_string()
        })?;
        let gravity = index(&GRAVITY_COLUMNS).ok_or_else(|| {
            "gravity needs all three columns gravity_x_mps2, gravity_y_mps2, gravity_z_mps2, or none"
                .to_string()
        })?;
        let payload = payload_columns(column)?;
        if !long && (orientation.is_some() || covariance.is_some()) {
            return Err("the wide layout (END_x, END_y, END_z for each end) carries positions only: orientations (qw ...) and covariances (cov_*_m2) are per point and need the long layout (end, x, y, z on one row per point); a tracker's noise is given to rig identify as --tracker".to_string());
        }
        let approach_names: Vec<String> = joint_names.iter().map(|n| approach_column(n)).collect();
        let approach_refs: Vec<&str> = approach_names.iter().map(String::as_str).collect();
        let approach = index(&approach_refs).ok_or_else(|| {
            format!(
                "approach needs a column for every movable joint ({}), or none",
                approach_names.join(", ")
            )
        })?;
        Ok(Columns {
            group: column.get("group").map(|c| c.index),
            sample: column.get("sample").map(|c| c.index),
            points,
            joints: joint_names.iter().map(|n| column[*n].clone()).collect(),
            orientation: orientation.map(to_array),
            covariance: covariance.map(to_array),
            approach,
            gravity: gravity.map(to_array),
            payload,
        })
    }
}

/// The payload columns: none, or `payload_kg` with `payload_link` and, optionally, all three
/// offset columns.
fn payload_columns(column: &HashMap<String, Column>) -> Result<Option<PayloadColumns>, String> {
    let [kg, link, x, y, z] = PAYLOAD_COLUMNS.map(|c| column.get(c));
    let offset = match (x, y, z) {
        (None, None, None) => None,
        (Some(x), Some(y), Some(z)) => Some([x.clone(), y.clone(), z.clone()]),
        _ => return Err("a payload's offset needs all three columns payload_x, payload_y, payload_z (each in m, or _mm), or none".to_string()),
    };
    match (kg, link) {
        (Some(kg), Some(link)) => Ok(Some(PayloadColumns {
            kg: kg.index,
            link: link.index,
            offset,
        })),
        (None, None) if offset.is_none() => Ok(None),
        (Some(_), None) => Err("column 'payload_kg' needs 'payload_link', the link that carries the payload".to_string()),
        _ => Err("the payload columns (payload_link, payload_x ...) need 'payload_kg', the mass each row was measured under".to_string()),
    }
}

fn to_array<const N: usize>(v: Vec<usize>) -> [usize; N] {
    let mut out = [0; N];
    out.copy_from_slice(&v[..N]);
    out
}

impl Named {
    /// Every header's quantity, each named once.
    fn of(headers: &csv::StringRecord, robot: &Robot) -> Result<Named, String> {
        let mut named = Named::default();
        let joint_names = robot.movable_names();
        let approach_names: Vec<String> = joint_names.iter().map(|n| approach_column(n)).collect();
        // The header that gave each quantity, plain or wide, for the "both give" message.
        let mut given_by: HashMap<String, String> = HashMap::new();
        for (index, header) in headers.iter().enumerate() {
            let unit = unit_of(header, robot)?;
            let name = unit.as_ref().map_or(header, |u| u.column.as_str());
            let column = Column {
                index,
                header: header.to_string(),
                to_si: unit.as_ref().map_or(1.0, |u| u.to_si),
            };
            let known = FIXED_COLUMNS.contains(&name)
                || ORIENTATION_COLUMNS.contains(&name)
                || COVARIANCE_COLUMNS.contains(&name)
                || GRAVITY_COLUMNS.contains(&name)
                || PAYLOAD_COLUMNS.contains(&name)
                || joint_names.contains(&name)
                || approach_names.iter().any(|a| a == name);
            let (key, wide) = match known {
                true => (name.to_string(), None),
                false => {
                    let (end, axis, to_si) = wide_point(header, robot)?;
                    let key = format!("{}_{}", robot.link(end).name, POINT_COLUMNS[axis]);
                    (key, Some((end, axis, to_si)))
                }
            };
            if let Some(earlier) = given_by.get(&key) {
                return Err(match earlier == header {
                    true => format!("column '{header}' appears twice"),
                    false => format!("columns '{earlier}' and '{header}' both give '{key}'"),
                });
            }
            given_by.insert(key.clone(), header.to_string());
            match wide {
                None => {
                    named.column.insert(key, column);
                }
                Some((end, axis, to_si)) => named.add_wide(end, axis, Column { to_si, ..column }),
            }
        }
        Ok(named)
    }

    fn add_wide(&mut self, end: LinkIndex, axis: usize, column: Column) {
        match self.wide.iter_mut().find(|(e, _)| *e == end) {
            Some((_, cols)) => cols[axis] = Some(column),
            None => {
                let mut cols = [None, None, None];
                cols[axis] = Some(column);
                self.wide.push((end, cols));
            }
        }
    }

    /// The layout the point columns give, each complete.
    fn points(&self, robot: &Robot) -> Result<PointColumns, String> {
        let long: Vec<&str> = ["end", "x", "y", "z"]
            .into_iter()
            .filter(|c| self.column.contains_key(*c))
            .collect();
        match (long.len(), self.wide.is_empty()) {
            (4, true) => {
                let xyz = POINT_COLUMNS.map(|c| self.column[c].clone());
                Ok(PointColumns::Long {
                    end: self.column["end"].index,
                    xyz,
                })
            }
            (0, false) => {
                let mut ends = Vec::with_capacity(self.wide.len());
                for (end, cols) in &self.wide {
                    let name = &robot.link(*end).name;
                    let [Some(x), Some(y), Some(z)] = cols.clone() else {
                        return Err(format!(
                            "end '{name}' needs all three columns {name}_x, {name}_y, {name}_z (each in m, or _mm)"
                        ));
                    };
                    ends.push((*end, [x, y, z]));
                }
                Ok(PointColumns::Wide(ends))
            }
            (0, true) => Err("no point columns: give end, x, y, z (one row per measured point) or END_x, END_y, END_z for each end (one row per configuration)".to_string()),
            (n, true) if n < 4 => Err(format!(
                "missing column '{}'",
                ["end", "x", "y", "z"]
                    .into_iter()
                    .find(|c| !long.contains(c))
                    .unwrap_or("end")
            )),
            _ => Err(format!(
                "the file mixes the long layout ({}) with the wide one (END_x ... per end): use one",
                long.join(", ")
            )),
        }
    }
}

/// The end, axis and factor to SI of a wide-layout point column (`smr1_x`, `smr1_x_mm`), or the
/// unknown-column message.
fn wide_point(header: &str, robot: &Robot) -> Result<(LinkIndex, usize, f64), String> {
    let (stem, to_si) = match (header.strip_suffix("_mm"), header.strip_suffix("_m")) {
        (Some(s), _) => (s, 1e-3),
        (None, Some(s)) => (s, 1.0),
        (None, None) => (header, 1.0),
    };
    let axis_of = POINT_COLUMNS
        .iter()
        .enumerate()
        .find_map(|(axis, c)| stem.strip_suffix(&format!("_{c}")).map(|end| (end, axis)));
    if let Some((end, axis)) = axis_of {
        if let Some(link) = robot.link_index(end) {
            return Ok((link, axis, to_si));
        }
        return Err(format!(
            "unknown column '{header}': '{end}' is neither a link of '{}' nor one of its movable joints ({}); if it is a target the URDF lacks (a reflector), give it to rig identify as --target {end}=LINK[,X,Y,Z] (the link carrying it, its offset in mm), or add it to the URDF as a link",
            robot.name(),
            robot.movable_names().join(", ")
        ));
    }
    Err(format!(
        "unknown column '{header}' (expected group, sample, and end, x, y, z (or x_mm ...) or END_x, END_y, END_z per end; optional qw, qx, qy, qz, cov_xx_m2 ... cov_zz_m2, gravity_x_mps2, gravity_y_mps2, gravity_z_mps2, payload_kg, payload_link, payload_x_m ... and approach_<joint>; and the movable joints of '{}' (NAME in rad or m, or NAME_deg, NAME_mm ...): {})",
        robot.name(),
        robot.movable_names().join(", ")
    ))
}

/// The columns of an optional group (`names`): `Some(Some(..))` when all are present,
/// `Some(None)` when none is, `None` when only some are.
fn all_or_none(column: &HashMap<String, Column>, names: &[&str]) -> Option<Option<Vec<usize>>> {
    let present = names.iter().filter(|c| column.contains_key(**c)).count();
    match present {
        0 => Some(None),
        n if n == names.len() => Some(Some(names.iter().map(|c| column[*c].index).collect())),
        _ => None,
    }
}
