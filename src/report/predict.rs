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
}

/// The fields of `model.json` a prediction reads.
#[derive(Debug, Deserialize)]
struct ModelJson {
    method: String,
    #[serde(default)]
    couplings: Vec<String>,
    model: CpcModel,
    #[serde(default)]
    compensation: Option<Compensation>,
    #[serde(default)]
    held: Vec<HeldJoint>,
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
        let names: Vec<&str> = json.model.joints.iter().map(|j| j.name.as_str()).collect();
        let ends_known = json
            .model
            .ends
            .iter()
            .all(|e| nominal.link_index(&e.name).is_some());
        if names != nominal.movable_names() || !ends_known {
            return Err(content(format!(
                "the model's joints ({}) and ends are not those of nominal.urdf's robot '{}' ({}): the folder mixes two identifications",
                names.join(", "),
                nominal.name(),
                nominal.movable_names().join(", ")
            )));
        }
        if let Some(c) = &json.compensation {
            check_compensation(c, &nominal).map_err(content)?;
        }
        Ok(SavedModel {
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

/// Refuses a compensation that is not of `nominal`'s joints (in configuration order, held ones
/// left out) and links.
fn check_compensation(c: &Compensation, nominal: &Robot) -> Result<(), String> {
    let names = nominal.movable_names();
    let mut from = 0;
    for j in &c.joints {
        match names[from..].iter().position(|n| *n == j.joint) {
            Some(i) => from += i + 1,
            None => {
                return Err(format!(
                    "the compensation's joint '{}' is not a movable joint of '{}' in order ({})",
                    j.joint,
                    nominal.name(),
                    names.join(", ")
                ));
            }
        }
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
