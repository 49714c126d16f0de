//! The unmutated inputs every case starts from: the shipped URDFs and scenario files (plus two
//! that use the keys the shipped ones leave out), and measurement files made in-test by
//! `rig::experiment::synth::synthesize` and `MeasurementSet::write_csv`, with their true robots.

use rig::experiment::synth::{SynthSpec, synthesize};
use rig::measure::observe::{MeasurementSystem, ObservationModel};
use rig::model::robot::Robot;

use crate::common;

/// A shipped URDF.
pub struct UrdfBase {
    /// File stem: `iis_head`, `scara`, `arm6`.
    pub name: &'static str,
    pub text: String,
    pub robot: Robot,
}

/// A measurement file made in-test.
pub struct CsvBase {
    pub name: &'static str,
    /// Stem of the nominal URDF the file is for.
    pub urdf: &'static str,
    pub robot: Robot,
    pub csv: Vec<u8>,
    /// The true robot standing in the measurement frame, as `rig synth` writes it.
    pub truth_urdf: String,
}

/// A scenario file.
pub struct ScenarioBase {
    pub name: String,
    /// As shipped, its robot relative to `scenarios/`.
    pub text: String,
    /// Reduced for the binary (one trial, three samples per joint, two test configurations, two
    /// sweep values) with `robot = "robot.urdf"`.
    pub reduced: String,
    /// Stem of the URDF it names.
    pub urdf: &'static str,
}

/// Every base input.
pub struct Bases {
    pub urdfs: Vec<UrdfBase>,
    pub csvs: Vec<CsvBase>,
    pub scenarios: Vec<ScenarioBase>,
}

/// Keys the shipped scenarios do not use: points measurement, the refined method, physics
/// overrides per joint and link, plan homes, asymmetric ranges, test range fraction.
const EXTRA_POINTS: &str = r#"name = "extra_points"
description = "points model, overrides, homes"
robot = "../urdf/iis_head.urdf"
seed = 3
trials = 2
methods = ["point", "refined"]

[truth]
origin_mm = 0.5
axis_deg = 0.3
per_trial = true

[nongeometric]
preset = "ideal"
backlash_deg = 0.02
stiffness_nm_per_rad = 700
gravity_m_per_s2 = 9.81

[nongeometric.joints.tilt]
backlash_deg = 0.1
friction_nm = 0.1

[[nongeometric.links]]
link = "verge_left_link"
stiffness_nm_per_rad = [300, 300, 2000]

[camera]
model = "points"
point_noise_mm = 0.05

[plan]
samples_per_joint = 5
test_configurations = 4
range_fraction = 0.6
test_range_fraction = 0.5
move_earlier_joints = true

[plan.joints.pan]
range_deg = [-30, 40]
home_deg = 5

[plan.joints.table_x]
range_mm = 100
home_mm = 10
"#;

/// The camera's every key, the pose methods, a sweep of the noise.
const EXTRA_CAMERA: &str = r#"name = "extra_camera"
robot = "../urdf/iis_head.urdf"
trials = 1
methods = ["point", "pose-joint", "pose-all", "refined"]

[nongeometric]
preset = "kinematic"

[camera]
model = "gaussian"
noise_px = 0.2
baseline_mm = 500
focal_mm = 16
pixel_um = 10
image_px = [800, 600]
distance_mm = 1400
max_angle_deg = 65
min_disks = 5
eccentricity_correction = false

[camera.plate]
rows = 3
cols = 4
pitch_mm = 18
disk_diameter_mm = 7

[plan]
samples_per_joint = 5
test_configurations = 3

[plan.joints.pan]
range_deg = 40

[sweep]
key = "camera.noise_px"
values = [0.1, 0.3]
"#;

/// Another robot, measured as points, pure kinematics.
const EXTRA_SCARA: &str = r#"name = "extra_scara"
robot = "../urdf/scara.urdf"
trials = 1
methods = ["point", "refined"]

[nongeometric]
preset = "kinematic"

[camera]
model = "points"
point_noise_mm = 0.02

[plan]
samples_per_joint = 5
test_configurations = 3
"#;

fn csv_base(name: &'static str, urdf: &'static str, robot: &Robot, spec: &SynthSpec) -> CsvBase {
    let problem = synthesize(robot, spec).expect("the base data synthesize");
    let mut csv = Vec::new();
    problem
        .data
        .write_csv(&mut csv, &problem.truth)
        .expect("the base data write");
    let truth = problem
        .truth
        .in_measurement_frame(&problem.world_from_root)
        .expect("the true robot stands in the measurement frame");
    CsvBase {
        name,
        urdf,
        robot: robot.clone(),
        csv,
        truth_urdf: rig::model::urdf::to_string(&truth).expect("the true robot writes"),
    }
}

/// Reduces a scenario for a cheap run of the binary and points it at `robot.urdf`.
fn reduce(text: &str) -> String {
    let mut t: toml::Table = text.parse().expect("a base scenario is TOML");
    t.insert("trials".into(), toml::Value::Integer(1));
    t.insert("robot".into(), toml::Value::String("robot.urdf".into()));
    let plan = t
        .entry("plan")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        .as_table_mut()
        .expect("[plan] is a table");
    plan.insert("samples_per_joint".into(), toml::Value::Integer(3));
    plan.insert("test_configurations".into(), toml::Value::Integer(2));
    if let Some(sweep) = t.get_mut("sweep").and_then(|s| s.as_table_mut())
        && let Some(values) = sweep.get_mut("values").and_then(|v| v.as_array_mut())
    {
        values.truncate(2);
    }
    if let Some(sweep) = t.get("sweep").and_then(|s| s.as_table())
        && sweep.get("key").and_then(|k| k.as_str()) == Some("plan.samples_per_joint")
    {
        // The sweep would undo the reduction: sweep small values instead.
        let sweep = t
            .get_mut("sweep")
            .and_then(|s| s.as_table_mut())
            .expect("the sweep");
        sweep.insert(
            "values".into(),
            toml::Value::Array(vec![toml::Value::Integer(3), toml::Value::Integer(4)]),
        );
    }
    toml::to_string(&t).expect("a table writes")
}

impl Bases {
    pub fn load() -> Bases {
        let urdfs: Vec<UrdfBase> = ["iis_head", "scara", "arm6"]
            .into_iter()
            .map(|name| {
                let text =
                    std::fs::read_to_string(common::crate_path(&format!("urdf/{name}.urdf")))
                        .expect("shipped URDF");
                UrdfBase {
                    name,
                    robot: rig::model::urdf::parse(&text, name).expect("shipped URDF parses"),
                    text,
                }
            })
            .collect();
        let head = &urdfs[0].robot;
        let small = SynthSpec {
            samples_per_joint: 6,
            test_samples: 4,
            noise_m: 0.05e-3,
            ..SynthSpec::default()
        };
        let csvs = vec![
            csv_base("head", "iis_head", head, &small),
            csv_base(
                "head_camera",
                "iis_head",
                head,
                &SynthSpec {
                    instrument: Some(rig::measure::instrument::Instrument::from(
                        MeasurementSystem::paper(ObservationModel::Gaussian { sigma_px: 0.1 }),
                    )),
                    ..small.clone()
                },
            ),
            csv_base(
                "scara",
                "scara",
                &urdfs[1].robot,
                &SynthSpec {
                    samples_per_joint: 5,
                    test_samples: 3,
                    noise_m: 0.1e-3,
                    seed: 2,
                    ..SynthSpec::default()
                },
            ),
            csv_base(
                "arm6",
                "arm6",
                &urdfs[2].robot,
                &SynthSpec {
                    samples_per_joint: 5,
                    test_samples: 3,
                    move_earlier_joints: true,
                    seed: 3,
                    ..SynthSpec::default()
                },
            ),
        ];
        let mut scenarios = Vec::new();
        for name in ["noisy", "ideal", "fig15", "fig16", "fig17", "range"] {
            let text =
                std::fs::read_to_string(common::crate_path(&format!("scenarios/{name}.toml")))
                    .expect("shipped scenario");
            scenarios.push(ScenarioBase {
                name: name.to_string(),
                reduced: reduce(&text),
                text,
                urdf: "iis_head",
            });
        }
        for (name, text, urdf) in [
            ("extra_points", EXTRA_POINTS, "iis_head"),
            ("extra_camera", EXTRA_CAMERA, "iis_head"),
            ("extra_scara", EXTRA_SCARA, "scara"),
        ] {
            scenarios.push(ScenarioBase {
                name: name.to_string(),
                reduced: reduce(text),
                text: text.to_string(),
                urdf,
            });
        }
        Bases {
            urdfs,
            csvs,
            scenarios,
        }
    }

    pub fn urdf(&self, name: &str) -> &UrdfBase {
        self.urdfs
            .iter()
            .find(|u| u.name == name)
            .expect("a shipped URDF")
    }
}
