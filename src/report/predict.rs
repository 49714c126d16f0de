//! `rig predict`'s files (docs/guide/deploy.md): a model folder `rig identify --out` wrote read
//! back ([`SavedModel::read`]: `model.json` with the nominal robot beside it), and the
//! predicted points against the measured ones (`predicted.csv`, [`predicted_csv`]).
//!
//! The prediction is the identification's own ([`crate::score::identification_points`]): the
//! CPC model with, for the compensated method, its compensation (loads, sides of the play,
//! bending), after the couplings the model was identified with; so on the data it was
//! identified from it reproduces `rig identify`'s held-out errors.

use std::io::Read as _;
use std::path::Path;

use nalgebra::Point3;
use serde::Deserialize;

use super::{ReportError, format_err};
use crate::identify::Identification;
use crate::identify::compensated::Compensation;
use crate::identify::held::HeldJoint;
use crate::input::{InputError, Kind};
use crate::measure::measurement::MeasurementSet;
use crate::model::cpc::CpcModel;
use crate::model::robot::Robot;

/// What `rig predict` needs of a model folder.
#[derive(Debug, Clone)]
pub struct SavedModel {
    /// The nominal robot with its targets (`nominal.urdf`).
    pub nominal: Robot,
    /// The method's name, as model.json states it.
    pub method: String,
    /// The couplings the data were read through, written out (`--couple`).
    pub couplings: Vec<String>,
    pub identification: Identification,
    /// Where the robot's base stands in the measurement frame (`None`: a model.json without
    /// it).
    pub measurement_from_base: Option<nalgebra::Isometry3<f64>>,
}

/// The fields of `model.json` a prediction reads.
#[derive(Debug, Deserialize)]
struct ModelJson {
    robot: String,
    method: String,
    #[serde(default)]
    couplings: Vec<String>,
    model: CpcModel,
    #[serde(default)]
    compensation: Option<Compensation>,
    #[serde(default)]
    held: Vec<HeldJoint>,
    #[serde(default)]
    measurement_from_base: Option<super::deploy::PoseJson>,
}

/// Why a model folder cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ModelFileError {
    #[error(transparent)]
    Input(#[from] InputError),
    #[error(transparent)]
    Urdf(#[from] crate::model::urdf::UrdfError),
    #[error("{}: {message}", crate::check::escape(&.path.display().to_string()))]
    Content {
        path: std::path::PathBuf,
        message: String,
    },
}

impl SavedModel {
    /// Reads `dir/model.json` and `dir/nominal.urdf`, checking that the model is finite and
    /// of that robot.
    pub fn read(dir: &Path) -> Result<SavedModel, ModelFileError> {
        let path = dir.join("model.json");
        let mut text = String::new();
        crate::input::open(&path, Kind::Model).and_then(|f| {
            crate::input::Bounded::new(f, Kind::Model)
                .read_to_string(&mut text)
                .map_err(|e| InputError::from_io(&path, e))
        })?;
        let content = |message: String| ModelFileError::Content {
            path: path.clone(),
            message,
        };
        let json: ModelJson = serde_json::from_str(&text)
            .map_err(|e| content(format!("not a model rig identify wrote: {e}")))?;
        crate::identify::check_model(&json.model).map_err(|e| content(e.to_string()))?;
        let nominal = crate::model::urdf::load(&dir.join("nominal.urdf"))?;
        check_saved(&json, &nominal).map_err(&content)?;
        let measurement_from_base = (json.measurement_from_base.as_ref())
            .map(|p| {
                p.pose()
                    .map_err(|e| content(format!("measurement_from_base: {e}")))
            })
            .transpose()?;
        Ok(SavedModel {
            measurement_from_base,
            nominal,
            method: json.method,
            couplings: json.couplings,
            identification: Identification {
                model: json.model,
                fits: Vec::new(),
                compensation: json.compensation,
                held: json.held,
            },
        })
    }
}

/// Refuses a saved model that is not of `nominal`'s robot (its name, joints and ends), whose
/// method is unknown or disagrees with its compensation, or whose compensation is not of the
/// robot's calibrated joints and links or states an impossible gravity.
fn check_saved(json: &ModelJson, nominal: &Robot) -> Result<(), String> {
    if json.robot != nominal.name() {
        return Err(format!(
            "the model is of robot '{}', nominal.urdf of '{}': the folder mixes two identifications",
            json.robot,
            nominal.name()
        ));
    }
    let names: Vec<&str> = json.model.joints.iter().map(|j| j.name.as_str()).collect();
    if names != nominal.movable_names() {
        return Err(format!(
            "the model's joints ({}) are not nominal.urdf's movable joints ({})",
            names.join(", "),
            nominal.movable_names().join(", ")
        ));
    }
    let missing: Vec<&str> = (json.model.ends.iter())
        .filter(|e| nominal.link_index(&e.name).is_none())
        .map(|e| e.name.as_str())
        .collect();
    if !missing.is_empty() {
        return Err(format!(
            "the model's ends {} are not links of nominal.urdf (its targets missing: the folder mixes two identifications)",
            missing.join(", ")
        ));
    }
    // The ends' joints and every joint's kind and parent, as the nominal robot has them: a
    // model of another structure would be indexed past its joints.
    let ends: Option<Vec<_>> = (json.model.ends.iter())
        .map(|e| nominal.link_index(&e.name))
        .collect();
    let drawn = ends
        .filter(|e| !e.is_empty())
        .and_then(|e| CpcModel::from_robot(nominal, &nalgebra::Isometry3::identity(), &e).ok());
    if !drawn.is_some_and(|d| json.model.same_structure(&d)) {
        return Err(
            "the model's joints (their kinds and parents) or its ends (their joints) are not those of nominal.urdf: the folder mixes two identifications, or model.json was edited"
                .to_string(),
        );
    }
    let method = crate::experiment::scenario::Method::from_name(&json.method)
        .ok_or_else(|| format!("method '{}' is not one of the rig's", json.method))?;
    let compensated = method == crate::experiment::scenario::Method::Compensated;
    match (&json.compensation, compensated) {
        (Some(c), true) => check_compensation(c, nominal, &json.held),
        (None, false) => Ok(()),
        (None, true) => Err("the compensated method's model has no compensation".to_string()),
        (Some(_), false) => Err(format!(
            "method '{}' has no compensation, but the model holds one",
            json.method
        )),
    }
}

/// Refuses a compensation that is not of `nominal`'s calibrated joints (every movable joint
/// but the `held` ones, in configuration order) and links, or whose gravity no measurement
/// file could state.
fn check_compensation(c: &Compensation, nominal: &Robot, held: &[HeldJoint]) -> Result<(), String> {
    let calibrated: Vec<&str> = (nominal.movable_names().into_iter())
        .filter(|n| held.iter().all(|h| h.joint != *n))
        .collect();
    let joints: Vec<&str> = c.joints.iter().map(|j| j.joint.as_str()).collect();
    if joints != calibrated {
        return Err(format!(
            "the compensation's joints ({}) are not the calibrated joints of '{}' ({})",
            joints.join(", "),
            nominal.name(),
            calibrated.join(", ")
        ));
    }
    if let Some(p) = &c.nominal_placement {
        let q = p.rotation.quaternion();
        let unit = (q.norm() - 1.0).abs() < 1e-9;
        let near = (p.translation.vector.iter()).all(|v| {
            crate::check::within(*v, -crate::check::MAX_LENGTH_M, crate::check::MAX_LENGTH_M)
        });
        if !unit || !near {
            return Err("the compensation's nominal_placement is not a pose (a unit quaternion, coordinates within 10 km)".to_string());
        }
    }
    if let Some(g) = &c.gravity_in_world_mps2 {
        crate::measure::measurement::check_gravity(g)
            .map_err(|e| format!("the compensation's gravity: {e}"))?;
    }
    match c
        .links
        .iter()
        .find(|l| nominal.link_index(&l.link).is_none())
    {
        Some(l) => Err(format!(
            "the compensation's link '{}' is not a link of '{}'",
            l.link,
            nominal.name()
        )),
        None => Ok(()),
    }
}

/// `predicted.csv`: per measured point, the predicted and the measured point (mm, measurement
/// frame) and their distance; a sample the model cannot predict is refused.
pub fn predicted_csv(
    robot: &Robot,
    model: &CpcModel,
    data: &MeasurementSet,
    predicted: &[Vec<Point3<f64>>],
) -> Result<String, ReportError> {
    let err = format_err("predicted.csv");
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["group", "sample", "end", "line"];
    header.extend([
        "predicted_x_mm",
        "predicted_y_mm",
        "predicted_z_mm",
        "measured_x_mm",
        "measured_y_mm",
        "measured_z_mm",
        "error_mm",
    ]);
    w.write_record(&header).map_err(|e| err(&e))?;
    for (s, points) in data.samples.iter().zip(predicted) {
        for p in &s.points {
            let name = &robot.link(p.end).name;
            let Some(at) = model.end_index(name).and_then(|e| points.get(e)) else {
                return Err(err(&format!(
                    "sample {} of group '{}': end '{name}' is not predicted",
                    s.id,
                    s.group.name(robot)
                )));
            };
            let mut row = vec![
                s.group.name(robot),
                s.id.to_string(),
                name.clone(),
                p.line.to_string(),
            ];
            row.extend(
                at.iter()
                    .chain(p.point_in_world.iter())
                    .map(|v| (v * 1e3).to_string()),
            );
            row.push(((p.point_in_world - at).norm() * 1e3).to_string());
            w.write_record(&row).map_err(|e| err(&e))?;
        }
    }
    let bytes = w.into_inner().map_err(|e| err(&e))?;
    String::from_utf8(bytes).map_err(|e| err(&e))
}
