//! The command line as clap parses it: one struct of flags per subcommand, the enumerated
//! choices (`--method`, `--camera`, `--preset`) as [`ValueEnum`]s, and the parsers of number
//! and count flags. These are the low-level arguments; each subcommand's module turns them into
//! the library's arguments.
//!
//! Units at this edge: millimetres and degrees in flags, SI inside.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

use rig::check;
use rig::experiment::plan;
use rig::experiment::shard::Shard;
use rig::truth::perturb::PerturbationSpec;

/// A virtual test rig for robot kinematic calibration.
#[derive(Debug, Parser)]
#[command(
    name = "rig",
    version = concat!(env!("CARGO_PKG_VERSION"), " (source ", env!("RIG_SOURCE_ID"), ")"),
    about,
    long_about = None
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Identify a robot's kinematic parameters from a measurement CSV file (point method).
    Identify(IdentifyArgs),
    /// Apply a model `rig identify --out DIR` wrote (geometry, couplings and the compensated
    /// method's compensation) to a measurement file's configurations: the predicted points
    /// against the measured ones.
    Predict(PredictArgs),
    /// Write a robot program from a model `rig identify --out DIR` wrote: each target point of
    /// a CSV file sent through the model's inverse (geometry, couplings and the compensated
    /// method's sag and backlash), in the controller's joint values, with approach waypoints
    /// where the joints approach unidirectionally.
    #[command(allow_negative_numbers = true)]
    Compensate(CompensateArgs),
    /// Write purely kinematic synthetic measurements of a perturbed robot (and its true URDF).
    #[command(allow_negative_numbers = true)]
    Synth(SynthArgs),
    /// Run a scenario (TOML): truth, physics, camera, identification and scoring over many
    /// trials, with a report. A bare name like `noisy.toml` is looked up in `scenarios/`.
    Scenario(ScenarioArgs),
    /// Design a calibration plan: the Cramér–Rao bound on the held-out error against each
    /// joint's motion range and the samples per joint, and (with --target-mm) the smallest plan
    /// that reaches a target.
    #[command(allow_negative_numbers = true)]
    Design(DesignArgs),
    /// Simulate a robot with backlash and compliance at one or more configurations and show how
    /// far physics moves its end links from pure kinematics.
    #[command(allow_negative_numbers = true)]
    Sim(SimArgs),
    /// Merge the shard reports of one scenario run (rig scenario FILE --shard K/N) into the
    /// report, tables and expectations the single run gives: byte-identical files.
    Merge(MergeArgs),
    /// Write a scenario for a robot: its target where the arm ends (or --target), off every
    /// joint's axis and facing the instrument, visible plans, the point, refined and
    /// compensated methods and derived physics, every choice commented in the file.
    Init(InitArgs),
    /// Draw what the camera sees in one trial of a scenario: each camera's image at every
    /// commanded configuration as PNG, with the measured disks and the reason for each lost one
    /// marked, and every disk in disks.csv.
    Render(RenderArgs),
}

#[derive(Debug, Args)]
pub struct InitArgs {
    /// The robot's URDF.
    pub urdf: PathBuf,
    /// The link that carries the target (default: where the arm ends, the tip of its longest
    /// chain of joints short of a gripper's or tool's joints).
    #[arg(long, value_name = "LINK")]
    pub target: Option<String>,
    /// Measure with a laser tracker and a reflector (the default).
    #[arg(long, conflicts_with = "camera")]
    pub tracker: bool,
    /// Measure with the stereo camera and a nine-disk plate.
    #[arg(long)]
    pub camera: bool,
    /// Monte-Carlo trials the scenario runs.
    #[arg(long, default_value_t = 20, value_parser = count::<1, { check::MAX_TRIALS }>)]
    pub trials: usize,
    /// The scenario file to write (default `<URDF stem>_tracker.toml` or `_camera.toml` in the
    /// current folder, whose folder must exist); an existing file only with --force.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace the scenario file if it exists (never the URDF or a mesh).
    #[arg(long)]
    pub force: bool,
    /// `load`: read the URDF's meshes as the scenario will (relative to the URDF, `package://`
    /// through ROS_PACKAGE_PATH), which hide targets; `ignore`: skip them, and write
    /// `meshes = "ignore"`.
    #[arg(long, value_enum, default_value_t = MeshesArg::Load)]
    pub meshes: MeshesArg,
}

#[derive(Debug, Args)]
pub struct RenderArgs {
    /// The scenario file (with a [camera] of model gaussian or render).
    pub file: PathBuf,
    /// Image directory (default `results/<scenario name>_render/`); replaced atomically, and
    /// only when it holds a previous report of the rig.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The trial to draw (its true robot, physics and noise, as the run has them).
    #[arg(long, default_value_t = 0)]
    pub trial: usize,
    /// With a [sweep], the sweep point to draw (0 for the first value).
    #[arg(long, default_value_t = 0)]
    pub point: usize,
    /// Draw only the first N commanded configurations (default: every one).
    #[arg(long, value_parser = count::<1, { check::MAX_TEST_CONFIGURATIONS }>)]
    pub limit: Option<usize>,
}

#[derive(Debug, Args)]
pub struct ScenarioArgs {
    /// The scenario file.
    pub file: PathBuf,
    /// Report directory (default `results/<scenario name>/`); replaced atomically.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: one per core; at most 256). Results do not depend on it.
    #[arg(long, value_parser = count::<1, { check::MAX_THREADS }>)]
    pub threads: Option<usize>,
    /// Also write the scenario's expectations as JUnit XML to this file (one test case per
    /// expectation and sweep point), after the report. A failed expectation exits with code 3.
    #[arg(long, conflicts_with = "shard")]
    pub junit: Option<PathBuf>,
    /// Run only shard K of N (K from 0 to N-1: a Slurm array's $SLURM_ARRAY_TASK_ID, a
    /// Kubernetes indexed Job's $JOB_COMPLETION_INDEX) and write its partial report (default
    /// `results/<scenario name>_shards/shard-K-of-N/`); `rig merge` joins the N of them.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<Shard>,
}

#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shard report directories (every shard of the run, once each, in any order).
    #[arg(required = true, num_args = 1..)]
    pub dirs: Vec<PathBuf>,
    /// Report directory (default `results/<scenario name>/`, as `rig scenario` writes it);
    /// replaced atomically, and only when it holds a previous scenario report.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The scenario file, when it is no longer where the shards ran it (it must be unchanged).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Also write the scenario's expectations as JUnit XML to this file. A failed expectation
    /// exits with code 3.
    #[arg(long)]
    pub junit: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct DesignArgs {
    /// The scenario file (its robot, truth, measurement system and plan; a sweep is ignored).
    pub file: PathBuf,
    /// Target RMS held-out position error, mm: recommend the smallest plan that reaches it.
    #[arg(long, value_parser = number)]
    pub target_mm: Option<f64>,
    /// Confirm the recommended plan by a Monte Carlo of this many trials (point and refined;
    /// with --select, the selected plan by the scenario's refining methods); needs --target-mm
    /// or --select.
    #[arg(long, value_parser = count::<1, { check::MAX_TRIALS }>)]
    pub confirm: Option<usize>,
    /// Select this many calibration configurations among candidates, the plan a list of them
    /// (docs/guide/design.md).
    #[arg(long, value_parser = count::<1, { rig::experiment::select::candidates::MAX_CANDIDATES }>)]
    pub select: Option<usize>,
    /// What the selection minimises: the predicted held-out error, or the D- or A-optimal
    /// criterion.
    #[arg(long, value_enum, default_value = "heldout", requires = "select")]
    pub criterion: CriterionArg,
    /// The model the selection is for: the geometric (CPC) model, or the compensated method's
    /// extended one.
    #[arg(
        long = "for",
        value_enum,
        default_value = "geometric",
        requires = "select"
    )]
    pub for_model: ModelArg,
    /// With --for compensated: only these terms, comma-separated (`tilt.stiffness`,
    /// `tilt.backlash`); by default every term the method identifies from the candidates.
    #[arg(long, requires = "select", value_delimiter = ',')]
    pub identify: Vec<String>,
    /// Candidates: the configurations of this file (as a list plan's file).
    #[arg(long, requires = "select", conflicts_with_all = ["candidates_random", "candidates_grid"])]
    pub candidates: Option<PathBuf>,
    /// Candidates: this many drawn uniformly within the plan's ranges, measurable by the
    /// instrument (the default: 1000).
    #[arg(long, requires = "select", conflicts_with = "candidates_grid", value_parser = count::<1, { rig::experiment::select::candidates::MAX_CANDIDATES }>)]
    pub candidates_random: Option<usize>,
    /// Candidates: a grid of this many values per calibrated joint over the plan's ranges.
    #[arg(long, requires = "select", value_parser = count::<2, 100>)]
    pub candidates_grid: Option<usize>,
    /// Configurations the predicted held-out error is averaged over (and as many drawn apart
    /// to check it on).
    #[arg(long, requires = "select", default_value_t = 1000, value_parser = count::<1, 100_000>)]
    pub evaluation: usize,
    /// Predict each servo stiffness's standard error when every calibration configuration is
    /// measured under these payloads, kg, comma-separated (`0,2,5`; on the plan's payload
    /// link, else the first target's); repeat to compare sets.
    #[arg(long, value_name = "KG,KG,...", conflicts_with = "select")]
    pub payloads: Vec<String>,
    /// Recommend the smallest payload set within the robot's rating that brings each servo
    /// stiffness the payloads load to this relative standard error (`10%`), or one joint's
    /// (`tilt=5%`); repeatable.
    #[arg(long, value_name = "[JOINT=]PERCENT%", conflicts_with = "select")]
    pub target_se: Vec<String>,
    /// Output directory (default `results/<scenario name>_design/`, with --select
    /// `results/<scenario name>_select/`).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// `rig design --for`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModelArg {
    /// The CPC model of the point and refined methods.
    Geometric,
    /// The compensated method's model: the CPC model with servo stiffness and backlash.
    Compensated,
}

/// `rig design --criterion`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum CriterionArg {
    /// The predicted RMS held-out position error over the working space.
    Heldout,
    /// D-optimal: the determinant of the information.
    D,
    /// A-optimal: the sum of the parameters' variances.
    A,
}

/// The starting physics parameter set of `rig sim`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PresetArg {
    /// Rigid, no play.
    Ideal,
    /// The IIS head's backlash, servo stiffness and link compliance on the head; on any other
    /// robot, `derived`.
    Realistic,
    /// Derived from the robot: servo stiffness from each joint's effort limit (0.1° or 20 µm at
    /// the limit), no backlash, no compliant link.
    Derived,
}

impl PresetArg {
    /// The name as given on the command line.
    pub fn name(self) -> &'static str {
        match self {
            PresetArg::Ideal => "ideal",
            PresetArg::Realistic => "realistic",
            PresetArg::Derived => "derived",
        }
    }
}

#[derive(Debug, Args)]
pub struct SimArgs {
    /// The robot (nominal, or a true robot written by `rig synth`).
    #[arg(long)]
    pub urdf: PathBuf,
    /// Starting parameter set.
    #[arg(long, value_enum, default_value_t = PresetArg::Realistic)]
    pub preset: PresetArg,
    /// Backlash (half-play) of every revolute joint, degrees.
    #[arg(long, value_parser = number)]
    pub backlash_deg: Option<f64>,
    /// Backlash (half-play) of every prismatic joint, mm.
    #[arg(long, value_parser = number)]
    pub backlash_mm: Option<f64>,
    /// Servo stiffness of every revolute joint, N·m/rad.
    #[arg(long, value_parser = number)]
    pub stiffness_nm_per_rad: Option<f64>,
    /// Servo stiffness of every prismatic joint, N/m.
    #[arg(long, value_parser = number)]
    pub stiffness_n_per_m: Option<f64>,
    /// Make a link compliant: LINK=K (N·m/rad about all three axes) or LINK=KX,KY,KZ. Repeatable.
    #[arg(long, value_name = "LINK=K")]
    pub compliance: Vec<String>,
    /// Carry a payload: LINK=KG, or LINK=KG,X,Y,Z with its offset in the link's frame (mm); the
    /// deflection it causes is printed against the robot without it.
    #[arg(long, value_name = "LINK=KG[,X,Y,Z]")]
    pub payload: Option<String>,
    /// A configuration to move to: NAME=VALUE[,NAME=VALUE...], values in URDF units (rad, m)
    /// or with a unit: 10deg, 0.2rad, 15mm, 0.015m. Joints not named keep their previous value
    /// (home at first). Repeatable: the configurations are visited in order.
    #[arg(long, value_name = "NAME=VALUE,...", required = true)]
    pub q: Vec<String>,
    /// A joint coupling (repeatable): `NAME=EXPR`, the URDF joint's value as a linear
    /// combination of the controller's (--q's) values, e.g. `joint_3=joint_3+joint_2` for
    /// an arm whose controller measures J3 from the horizontal; joints not named are the
    /// controller's values themselves.
    #[arg(long = "couple", value_name = "NAME=EXPR")]
    pub couplings: Vec<String>,
}

/// The identification method of `rig identify`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// Method-I, the closed-form point method.
    Point,
    /// Method-III, pose-based, translations joint by joint (needs qw,qx,qy,qz).
    PoseJoint,
    /// Method-II, pose-based, all translations at once (needs qw,qx,qy,qz).
    PoseAll,
    /// Maximum likelihood from Method-I (weighted by the cov_*_m2 columns when present).
    Refined,
    /// Maximum likelihood with servo and link compliance and backlash, from Method-I (uses the
    /// approach_<joint> columns when present, and the URDF's inertials for the loads).
    Compensated,
}

impl From<MethodArg> for rig::experiment::scenario::Method {
    fn from(m: MethodArg) -> Self {
        use rig::experiment::scenario::Method;
        match m {
            MethodArg::Point => Method::Point,
            MethodArg::PoseJoint => Method::PoseJoint,
            MethodArg::PoseAll => Method::PoseAll,
            MethodArg::Refined => Method::Refined,
            MethodArg::Compensated => Method::Compensated,
        }
    }
}

#[derive(Debug, Args)]
pub struct IdentifyArgs {
    /// The nominal URDF of the robot (its structure and joint names).
    #[arg(long)]
    pub urdf: PathBuf,
    /// The measurement file (CSV; see the README for the format).
    #[arg(long)]
    pub data: PathBuf,
    /// Directory to write calibrated.urdf, model.json and residuals.csv into.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The true URDF, when known (e.g. from `rig synth`): also score against it.
    #[arg(long)]
    pub truth: Option<PathBuf>,
    /// Identification method.
    #[arg(long, value_enum, default_value_t = MethodArg::Point)]
    pub method: MethodArg,
    /// A measured target the URDF lacks (repeatable): `NAME=LINK` (at the link's frame),
    /// `NAME=LINK,X,Y,Z` (mm from it) or `NAME=LINK,X,Y,Z,ROLL,PITCH,YAW` (and degrees), its
    /// `NAME` the measurement file's `end`. The offset is a starting guess: the methods identify
    /// where the target is. calibrated.urdf holds the targets as links.
    #[arg(long = "target", value_name = "NAME=LINK[,X,Y,Z[,R,P,Y]]")]
    pub targets: Vec<String>,
    /// The points come from a laser tracker at the measurement frame's origin: each gets the
    /// covariance of its noise model (range UM µm + PPM per million of the distance, each angle
    /// URAD µrad; default 5,1,3), so that χ², the bound and the outlier gate mean something.
    #[arg(long, value_name = "UM,PPM,URAD", num_args = 0..=1, default_missing_value = "5,1,3", conflicts_with = "noise_mm")]
    pub tracker: Option<String>,
    /// Every point's noise, mm (one standard deviation per coordinate).
    #[arg(
        long,
        value_name = "MM",
        conflicts_with = "camera_noise_px",
        allow_negative_numbers = true
    )]
    pub noise_mm: Option<f64>,
    /// The points are plates measured by the paper's stereo camera (the measurement frame its
    /// rig's) with this image noise per disk coordinate, pixels: each point gets the first-order
    /// covariance of its plate's pose (needs qw, qx, qy, qz).
    #[arg(
        long,
        value_name = "PX",
        conflicts_with = "tracker",
        allow_negative_numbers = true
    )]
    pub camera_noise_px: Option<f64>,
    /// A joint coupling (repeatable): `NAME=EXPR`, the URDF joint's value as a linear
    /// combination of the controller's (the file's) values, e.g. `joint_3=joint_3+joint_2` for
    /// an arm whose controller measures J3 from the horizontal; joints not named are the
    /// controller's values themselves.
    #[arg(long = "couple", value_name = "NAME=EXPR")]
    pub couplings: Vec<String>,
}

#[derive(Debug, Args)]
pub struct PredictArgs {
    /// The folder `rig identify --out DIR` wrote (model.json and nominal.urdf).
    #[arg(long)]
    pub model: PathBuf,
    /// The measurement file whose configurations to predict (its points are compared with the
    /// prediction); read with the model's couplings.
    #[arg(long)]
    pub data: PathBuf,
    /// Write every predicted point beside the measured one (CSV, mm) to this file.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct CompensateArgs {
    /// The folder `rig identify --out DIR` wrote (model.json and nominal.urdf).
    #[arg(long)]
    pub model: PathBuf,
    /// The targets: a CSV with x_mm, y_mm, z_mm (or x_m, y_m, z_m), when the model has several
    /// ends target (an end's name), and optionally every joint's value (NAME_deg, NAME_mm, as
    /// in measurement files: the configuration taught for the target, where its inverse
    /// starts); one row per target, in the program's order.
    #[arg(long)]
    pub targets: PathBuf,
    /// The frame the targets are given in: the robot's base frame (the calibrated URDF's), or
    /// the measurement frame (the instrument's).
    #[arg(long, value_enum, default_value_t = FrameArg::Base)]
    pub frame: FrameArg,
    /// How every joint reaches its targets: straight, or by a final move in the + direction
    /// from a waypoint --pre-travel-deg (or -mm) below.
    #[arg(long, value_enum, default_value_t = ApproachArg::Direct)]
    pub approach: ApproachArg,
    /// Hold each end frame's orientation at the one the model gives at its target's joint
    /// values (the targets file must give every joint's, the configuration taught for it).
    #[arg(long)]
    pub hold_orientation: bool,
    /// The unidirectional approach's back-off of the revolute joints, degrees [default: 1].
    #[arg(long, value_parser = number)]
    pub pre_travel_deg: Option<f64>,
    /// The unidirectional approach's back-off of the prismatic joints, mm [default: 1].
    #[arg(long, value_parser = number)]
    pub pre_travel_mm: Option<f64>,
    /// Write the program (CSV: every step, every joint in the controller's values) to this file.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// The frame `rig compensate`'s targets are given in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FrameArg {
    /// The robot's base frame (the calibrated URDF's root).
    Base,
    /// The measurement frame (the instrument's).
    Measurement,
}

/// How `rig compensate`'s joints reach their targets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ApproachArg {
    /// Straight from the previous target.
    Direct,
    /// By a final move in the + direction from a waypoint the pre-travel below.
    Unidirectional,
}

/// How `rig synth` measures the plate points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum CameraArg {
    /// The true points plus --noise-mm.
    None,
    /// The virtual stereo camera, disk images plus --noise-px.
    Gaussian,
    /// The virtual stereo camera, rendered images.
    Render,
    /// A laser tracker measuring a reflector on every target (5 µm + 1 ppm in range, 3 µrad
    /// per angle, 30° acceptance), 2 m from the targets.
    Tracker,
}

#[derive(Debug, Args)]
pub struct SynthArgs {
    /// The nominal URDF.
    #[arg(long)]
    pub urdf: PathBuf,
    /// The measurement file to write; the true URDF goes beside it as <stem>_true.urdf.
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of every random draw (truth, motion, noise).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Standard deviation of the point noise per coordinate, mm (with `--camera none`; default
    /// 0).
    #[arg(long, value_parser = number)]
    pub noise_mm: Option<f64>,
    /// Calibration samples per joint (3 to 1000).
    #[arg(long, default_value_t = plan::DEFAULT_SAMPLES_PER_JOINT,
          value_parser = count::<{ plan::MIN_SAMPLES_PER_JOINT }, { check::MAX_SAMPLES_PER_JOINT }>)]
    pub samples_per_joint: usize,
    /// Held-out test configurations (at most 10 000).
    #[arg(long, default_value_t = plan::DEFAULT_TEST_CONFIGURATIONS,
          value_parser = count::<0, { check::MAX_TEST_CONFIGURATIONS }>)]
    pub test_samples: usize,
    /// Std of joint-origin position errors of the true robot, mm.
    #[arg(long, default_value_t = PerturbationSpec::default().origin_mm, value_parser = number)]
    pub origin_mm: f64,
    /// Std of joint-origin rotation errors, degrees.
    #[arg(long, default_value_t = PerturbationSpec::default().origin_deg, value_parser = number)]
    pub origin_deg: f64,
    /// Std of joint-axis tilts, degrees.
    #[arg(long, default_value_t = PerturbationSpec::default().axis_deg, value_parser = number)]
    pub axis_deg: f64,
    /// Std of encoder zero offsets of revolute joints, degrees.
    #[arg(long, default_value_t = PerturbationSpec::default().encoder_deg, value_parser = number)]
    pub encoder_deg: f64,
    /// Fraction of each joint's range that its sweep covers, in (0, 1].
    #[arg(long, default_value_t = plan::DEFAULT_RANGE_FRACTION, value_parser = number)]
    pub range_fraction: f64,
    /// Move the joints before the calibrated one at random within each group.
    #[arg(long)]
    pub move_earlier_joints: bool,
    /// The configuration every joint holds while another is swept: NAME=VALUE[,NAME=VALUE...]
    /// (as `rig sim --q`; joints not named at home, zero clamped into their limits), like a
    /// scenario's `home_deg` / `home_mm`
    #[arg(long, value_name = "NAME=VALUE,...")]
    pub home: Option<String>,
    /// How points are measured.
    #[arg(long, value_enum, default_value_t = CameraArg::None)]
    pub camera: CameraArg,
    /// What is measured (repeatable): `LINK` (its frame), `LINK,X,Y,Z` (mm from its frame) or
    /// `LINK,X,Y,Z,ROLL,PITCH,YAW` (and degrees, as a URDF origin), like a scenario's
    /// `[[targets]]`, optionally named `NAME=LINK,...`; a target with an offset is a new link
    /// (`NAME`, or `LINK_target`, `LINK_target_2`, ...), written in `<stem>_nominal.urdf`.
    /// Default: every leaf link some joint moves.
    #[arg(long = "target", value_name = "[NAME=]LINK[,X,Y,Z[,R,P,Y]]")]
    pub targets: Vec<String>,
    /// Image noise of the `gaussian` camera, pixels per coordinate (default 0.1).
    #[arg(long, value_parser = number)]
    pub noise_px: Option<f64>,
    /// `load`: read the URDF's meshes (relative to the URDF, `package://` through
    /// ROS_PACKAGE_PATH), which hide targets from --camera and --tracker; `ignore`: skip them.
    #[arg(long, value_enum, default_value_t = MeshesArg::Load)]
    pub meshes: MeshesArg,
    /// A joint coupling (repeatable): `NAME=EXPR`, the URDF joint's value as a linear
    /// combination of the controller's (the file's) values, written in the file, e.g. `joint_3=joint_3+joint_2` for
    /// an arm whose controller measures J3 from the horizontal; joints not named are the
    /// controller's values themselves.
    #[arg(long = "couple", value_name = "NAME=EXPR")]
    pub couplings: Vec<String>,
    /// `long`: one row per measured point; `wide`: one row per configuration with END_x,
    /// END_y, END_z for every end, as tracker software exports (positions only).
    #[arg(long, value_enum, default_value_t = LayoutArg::Long)]
    pub layout: LayoutArg,
    /// `si`: metres and radians; `mm-deg`: points in mm (`x_mm`), revolute joints in degrees
    /// (`NAME_deg`), prismatic ones in mm (`NAME_mm`).
    #[arg(long, value_enum, default_value_t = UnitsArg::Si)]
    pub units: UnitsArg,
}

/// The layout of `rig synth`'s file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LayoutArg {
    Long,
    Wide,
}

/// The units of `rig synth`'s file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum UnitsArg {
    Si,
    MmDeg,
}

/// Whether `rig synth` reads the robot's meshes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MeshesArg {
    Load,
    Ignore,
}

/// A number flag: finite, and not so small that it reads as 0.
fn number(text: &str) -> Result<f64, check::NumberError> {
    check::parse_f64(text)
}

/// A count flag within `LO..=HI`.
fn count<const LO: usize, const HI: usize>(text: &str) -> Result<usize, String> {
    let n: usize = text
        .trim()
        .parse()
        .map_err(|_| format!("'{text}' is not a whole number from {LO} to {HI}"))?;
    if (LO..=HI).contains(&n) {
        Ok(n)
    } else {
        Err(format!("{n} is not from {LO} to {HI}"))
    }
}
