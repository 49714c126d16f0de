//! Meshes (docs/guide/meshes.md): a link's collision mesh hides a target from the tracker as the
//! same box given as a URDF `<box>` does, and hides nothing when the scenario says
//! `meshes = "ignore"`; `package://` paths found through `[packages]` and `ROS_PACKAGE_PATH`; a
//! missing mesh's error; STL (ASCII and binary), OBJ and COLLADA read to the same triangles.
//!
//! The screen is a cube of 0.125 m (tests/data/meshes/box.*, written for these tests; every
//! coordinate ±0.0625, exact in f32) on a link `screen` fixed to the shipped arm's base, halfway
//! between the tracker and the arm's reflector at home.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Vector3};

use crate::common;
use rig::experiment::scenario::{Measurement, Scenario};
use rig::measure::instrument::Instrument;
use rig::measure::scene::Scene;
use rig::measure::view::{View, ViewLoss};
use rig::model::mesh::read;

const HALF: f64 = 0.0625;
/// The screen's scale: a cube of 31.25 mm, which hides the reflector near home only.
const SCALE: f64 = 0.25;

fn fixture(name: &str) -> PathBuf {
    common::crate_path(&format!("tests/data/meshes/{name}"))
}

/// The scenario around `robot` (a file name in the scenario's folder), with `extra`: top-level
/// keys, then tables (`[packages]`), split at the first `[`.
fn scenario_text(robot: &str, extra: &str) -> String {
    let (keys, tables) = extra.split_at(extra.find('[').unwrap_or(extra.len()));
    format!(
        r#"robot = "{robot}"
{keys}
trials = 1
methods = ["refined"]

[nongeometric]
preset = "kinematic"

[tracker]
distance_mm = 3000.0

[[targets]]
name = "smr"
link = "tool0"
kind = "reflector"
xyz_mm = [0.0, 10.0, 0.0]
rpy_deg = [-90.0, 0.0, 0.0]

[plan]
samples_per_joint = 20
test_configurations = 19
range_fraction = 0.5

[plan.joints.shoulder_pan]
range_deg = 15

[plan.joints.wrist_2]
range_deg = 15

{tables}
"#
    )
}

fn parse(dir: &Path, text: &str) -> Result<Scenario, String> {
    let path = dir.join("screen.toml");
    std::fs::write(&path, text).unwrap();
    rig::experiment::scenario::load(&path)
        .map(|mut set| set.points.remove(0))
        .map_err(|e| e.to_string())
}

/// Every link's pose in the measurement frame at home.
fn world_at_home(s: &Scenario) -> Vec<Isometry3<f64>> {
    let q = s.robot.home();
    (s.robot.root_from_links(&q).iter())
        .map(|p| s.world_from_root * p)
        .collect()
}

/// The reflector's view at home.
fn home_view(s: &Scenario) -> View {
    let Measurement::Instrument(Instrument::Tracker(t)) = &s.measurement else {
        panic!("the scenario has a tracker");
    };
    t.observe(&s.robot, &world_at_home(s), &s.ends, None)
        .remove(0)
}

/// The shipped arm with a link `screen` fixed to its base at `xyz` (base frame) whose elements
/// are `body` (or, without a `<`, whose collision geometry is `body`).
fn arm_with_screen(xyz: &Vector3<f64>, body: &str) -> String {
    let arm = std::fs::read_to_string(common::crate_path("urdf/arm6.urdf")).unwrap();
    let body = if body.starts_with("<collision") || body.starts_with("<visual") {
        body.to_string()
    } else {
        format!("<collision><geometry>{body}</geometry></collision>")
    };
    let screen = format!(
        r#"  <link name="screen">{body}</link>
  <joint name="screen_mount" type="fixed"><parent link="base_link"/><child link="screen"/><origin xyz="{} {} {}"/></joint>
</robot>"#,
        xyz.x, xyz.y, xyz.z
    );
    arm.replace("</robot>", &screen)
}

/// A folder with the arm (URDF `arm.urdf`) whose screen is `geometry`, and where the screen
/// goes: halfway from the tracker to the reflector at home, in the base frame.
fn setup(geometry: &str) -> (tempfile::TempDir, Vector3<f64>) {
    let dir = tempfile::tempdir().unwrap();
    let arm = common::crate_path("urdf/arm6.urdf");
    let plain = parse(dir.path(), &scenario_text(&arm.display().to_string(), "")).unwrap();
    let world = world_at_home(&plain);
    let reflector = world[plain.ends[0].get()].translation.vector;
    let at = plain.world_from_root.inverse() * Point3::from(reflector * 0.5);
    std::fs::write(
        dir.path().join("arm.urdf"),
        arm_with_screen(&at.coords, geometry),
    )
    .unwrap();
    (dir, at.coords)
}

fn copy_box(dir: &Path, to: &str) {
    let to = dir.join(to);
    std::fs::create_dir_all(to.parent().unwrap()).unwrap();
    std::fs::copy(fixture("box.stl"), to).unwrap();
}

fn hidden_by_screen() -> View {
    Err(ViewLoss::HiddenBy {
        link: "screen".into(),
    })
}

#[test]
fn a_mesh_hides_the_target_as_its_box_does_and_ignored_hides_nothing() {
    let mesh = format!(
        r#"<mesh filename="package://screens/meshes/box.stl" scale="{SCALE} {SCALE} {SCALE}"/>"#
    );
    let (dir, _) = setup(&mesh);
    let d = dir.path();
    copy_box(d, "pkgs/screens/meshes/box.stl");
    let packages = "[packages]\nscreens = \"pkgs/screens\"\n";
    let with_mesh = parse(d, &scenario_text("arm.urdf", packages)).unwrap();
    assert_eq!(with_mesh.robot.loaded_mesh_count(), 1);
    assert_eq!(home_view(&with_mesh), hidden_by_screen());

    // The same link without its mesh: measured.
    let ignored = parse(
        d,
        &scenario_text("arm.urdf", &format!("meshes = \"ignore\"\n{packages}")),
    )
    .unwrap();
    assert_eq!(ignored.robot.loaded_mesh_count(), 0);
    let view = home_view(&ignored);
    assert!(view.is_ok(), "{view:?}");

    // The same box as a URDF <box>: the same verdict, the ray stopped at the same face.
    let size = 2.0 * HALF * SCALE;
    let (box_dir, _) = setup(&format!(r#"<box size="{size} {size} {size}"/>"#));
    let with_box = parse(box_dir.path(), &scenario_text("arm.urdf", "")).unwrap();
    assert_eq!(home_view(&with_box), hidden_by_screen());
    let hit = |s: &Scenario| {
        let world = world_at_home(s);
        let target = world[s.ends[0].get()].translation.vector;
        let r = target.norm();
        Scene::new(&s.robot, &world)
            .first_hit(&Point3::origin(), &(target / r), r)
            .expect("the screen is hit")
    };
    let (m, b) = (hit(&with_mesh), hit(&with_box));
    assert_eq!(m.link, b.link);
    assert!((m.distance - b.distance).abs() < 1e-12, "{m:?} {b:?}");
    assert!(m.distance > 1.0, "{m:?}");

    // Over a whole run: views lost to the screen, the same ones with the mesh as with the box,
    // none with the mesh ignored.
    let lost = |s: &Scenario| {
        let set = rig::experiment::scenario::ScenarioSet {
            name: "screen".into(),
            source: d.join("screen.toml"),
            sweep: None,
            points: vec![s.clone()],
            expectations: vec![],
        };
        let (_, summary) = common::run_and_summarise(&set, 2);
        let screen: Vec<(String, usize)> = (summary.points[0].lost_views.iter())
            .filter(|l| l.cause == hidden_by_screen().unwrap_err())
            .map(|l| (l.group.clone(), l.views))
            .collect();
        screen
    };
    let by_mesh = lost(&with_mesh);
    assert!(!by_mesh.is_empty());
    assert_eq!(by_mesh, lost(&with_box));
    assert_eq!(lost(&ignored), vec![]);
}

#[test]
fn a_missing_mesh_is_an_error_naming_the_link_and_the_path() {
    let (dir, _) = setup(r#"<mesh filename="meshes/box.stl" scale="0.5 0.5 0.5"/>"#);
    let d = dir.path();
    let err = parse(d, &scenario_text("arm.urdf", "")).unwrap_err();
    let urdf = d.join("arm.urdf");
    let tried = d.join("meshes/box.stl");
    assert_eq!(
        err,
        format!(
            "{}: robot: {}: link 'screen' collision 1: mesh 'meshes/box.stl': {}: cannot read: No such file or directory (os error 2); meshes = \"ignore\" in the scenario skips meshes",
            d.join("screen.toml").display(),
            urdf.display(),
            tried.display()
        )
    );
    // Ignored, the scenario reads; given, the scaled mesh hides the target.
    assert!(parse(d, &scenario_text("arm.urdf", "meshes = \"ignore\"")).is_ok());
    copy_box(d, "meshes/box.stl");
    let s = parse(d, &scenario_text("arm.urdf", "")).unwrap();
    assert_eq!(home_view(&s), hidden_by_screen());
    // The mesh is one of the run's inputs, which no output may replace.
    assert_eq!(s.mesh_files, vec![tried.clone()]);
    let err = parse(d, &scenario_text("arm.urdf", "meshes = \"skip\"")).unwrap_err();
    assert!(
        err.ends_with("meshes: must be \"load\" or \"ignore\" (got \"skip\")"),
        "{err}"
    );
}

#[test]
fn package_paths_are_found_through_ros_package_path() {
    let (dir, _) = setup(&format!(
        r#"<mesh filename="package://screens/meshes/box.stl" scale="{SCALE} {SCALE} {SCALE}"/>"#
    ));
    let d = dir.path();
    copy_box(d, "ws/src/group/screens/meshes/box.stl");
    std::fs::write(d.join("screen.toml"), scenario_text("arm.urdf", "")).unwrap();
    let run = |ros: Option<&str>| {
        let mut c = common::rig_command(d, &["scenario", "screen.toml", "--threads", "1"]);
        match ros {
            Some(v) => c.env("ROS_PACKAGE_PATH", v),
            None => c.env_remove("ROS_PACKAGE_PATH"),
        };
        let out = c.output().unwrap();
        (
            out.status.success(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (ok, stderr) = run(None);
    assert!(!ok);
    assert!(
        stderr.contains("link 'screen' collision 1: mesh 'package://screens/meshes/box.stl': package 'screens' is not in the scenario's [packages] and ROS_PACKAGE_PATH is unset or empty: add screens = \"FOLDER\" to [packages]; meshes = \"ignore\" in the scenario skips meshes"),
        "{stderr}"
    );
    // Found below the second entry (a relative one, from the working folder): the screen hides
    // the reflector near home, where the wrist's joints hardly move it, so the trial fails
    // naming the screen.
    let (ok, stderr) = run(Some("/nonexistent:ws/src"));
    assert!(!ok);
    assert!(
        stderr.contains("note: arm.urdf: 1 of 1 mesh shape read: they hide targets"),
        "{stderr}"
    );
    assert!(
        stderr.contains("no samples in group 'wrist_2'") && stderr.contains("20 hidden by screen"),
        "{stderr}"
    );
    // The same link without its mesh: the run succeeds, nothing hidden by the screen.
    std::fs::write(
        d.join("screen.toml"),
        scenario_text("arm.urdf", "meshes = \"ignore\""),
    )
    .unwrap();
    let (ok, stderr) = run(None);
    assert!(ok, "{stderr}");
    assert!(
        stderr.contains("note: arm.urdf: 1 mesh shape is kept in written URDFs but not used for physics or occlusion (meshes = \"ignore\")"),
        "{stderr}"
    );
    let summary = std::fs::read_to_string(d.join("results/screen/summary.json")).unwrap();
    assert!(!summary.contains("hidden by screen"), "{summary}");
}

#[test]
fn a_link_without_collision_is_seen_by_its_visual_geometry() {
    let mesh = |file: &str| {
        format!(r#"<geometry><mesh filename="{file}" scale="{SCALE} {SCALE} {SCALE}"/></geometry>"#)
    };
    // Collision geometry given: the visual mesh is not read (its file may be absent).
    let size = 2.0 * HALF * SCALE;
    let both = format!(
        r#"<visual>{}</visual><collision><geometry><box size="{size} {size} {size}"/></geometry></collision>"#,
        mesh("absent.stl")
    );
    let (dir, _) = setup(&both);
    let s = parse(dir.path(), &scenario_text("arm.urdf", "")).unwrap();
    assert_eq!((s.robot.mesh_count(), s.robot.loaded_mesh_count()), (1, 0));
    assert_eq!(home_view(&s), hidden_by_screen());
    // Only visual geometry: it hides, and a missing file is named as the visual element.
    let (dir, _) = setup(&format!("<visual>{}</visual>", mesh("box.stl")));
    let d = dir.path();
    let err = parse(d, &scenario_text("arm.urdf", "")).unwrap_err();
    assert!(
        err.contains("link 'screen' visual 1: mesh 'box.stl': "),
        "{err}"
    );
    copy_box(d, "box.stl");
    let s = parse(d, &scenario_text("arm.urdf", "")).unwrap();
    assert_eq!(s.robot.loaded_mesh_count(), 1);
    assert_eq!(home_view(&s), hidden_by_screen());
}

/// Each triangle as its three corners.
fn corners(m: &rig::model::robot::TriangleMesh) -> Vec<[Point3<f64>; 3]> {
    let v = m.vertices();
    (m.triangles().iter())
        .map(|t| t.map(|i| v[i as usize]))
        .collect()
}

/// A binary STL of the triangles of `m`.
fn binary_stl(m: &rig::model::robot::TriangleMesh) -> Vec<u8> {
    let mut out = vec![0u8; 80];
    out.extend((m.triangles().len() as u32).to_le_bytes());
    for t in corners(m) {
        out.extend([0u8; 12]);
        for p in t {
            for c in p.iter() {
                out.extend((*c as f32).to_le_bytes());
            }
        }
        out.extend([0u8; 2]);
    }
    out
}

#[test]
fn stl_obj_and_collada_give_the_same_triangles() {
    let one = [1.0; 3];
    let stl = read::read(&fixture("box.stl"), one).unwrap();
    assert_eq!(stl.triangles().len(), 12);
    let c = corners(&stl);
    assert!(
        c.iter()
            .flatten()
            .all(|p| p.iter().all(|x| x.abs() == HALF))
    );
    for f in ["box.obj", "box.dae"] {
        let m = read::read(&fixture(f), one).unwrap();
        assert_eq!(corners(&m), c, "{f}");
    }
    let binary = read::parse(&binary_stl(&stl), Path::new("box.stl"), one).unwrap();
    assert_eq!(corners(&binary), c);
    // The URDF scale, per axis.
    let scaled = read::read(&fixture("box.obj"), [2.0, 1.0, -0.5]).unwrap();
    for (s, t) in corners(&scaled).iter().zip(&c) {
        for (p, q) in s.iter().zip(t) {
            assert_eq!(
                p.coords,
                q.coords.component_mul(&Vector3::new(2.0, 1.0, -0.5))
            );
        }
    }
    // Not a mesh, and a mesh without triangles.
    assert_eq!(
        read::parse(b"hello", Path::new("x.txt"), one).unwrap_err(),
        "it is not an STL, OBJ or COLLADA file"
    );
    assert_eq!(
        read::parse(b"v 0 0 0\n", Path::new("x.obj"), one).unwrap_err(),
        "it has no triangles"
    );
}

/// The head's first plate behind a screen mesh: `rig render` draws it hidden by the screen.
#[test]
fn rig_render_sees_a_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let text = |robot: &str| {
        format!(
            "robot = \"{robot}\"\ntrials = 1\n\n[nongeometric]\npreset = \"kinematic\"\n\n[camera]\nmodel = \"gaussian\"\n"
        )
    };
    let head = common::crate_path("urdf/iis_head.urdf");
    let plain = parse(d, &text(&head.display().to_string())).unwrap();
    let world = world_at_home(&plain);
    let plate = world[plain.ends[0].get()].translation.vector;
    let at = plain.world_from_root.inverse() * Point3::from(plate * 0.5);
    let urdf = std::fs::read_to_string(&head).unwrap().replace(
        "</robot>",
        &format!(
            r#"  <link name="screen"><collision><geometry><mesh filename="box.obj"/></geometry></collision></link>
  <joint name="screen_mount" type="fixed"><parent link="base_link"/><child link="screen"/><origin xyz="{} {} {}"/></joint>
</robot>"#,
            at.x, at.y, at.z
        ),
    );
    std::fs::write(d.join("head.urdf"), urdf).unwrap();
    std::fs::copy(fixture("box.obj"), d.join("box.obj")).unwrap();
    std::fs::write(d.join("screen.toml"), text("head.urdf")).unwrap();
    let (ok, stdout, stderr) = common::run_rig(d, &["render", "screen.toml", "--limit", "1"]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("hidden by screen"), "{stdout}");
    let disks = std::fs::read_to_string(d.join("results/screen_render/disks.csv")).unwrap();
    assert!(
        disks.contains(",hidden from the right camera by screen,"),
        "{disks}"
    );
    // Ignored, the screen hides nothing.
    std::fs::write(
        d.join("screen.toml"),
        format!("meshes = \"ignore\"\n{}", text("head.urdf")),
    )
    .unwrap();
    let (ok, stdout, stderr) = common::run_rig(d, &["render", "screen.toml", "--limit", "1"]);
    assert!(ok, "{stderr}");
    assert!(!stdout.contains("by screen"), "{stdout}");
    let disks = std::fs::read_to_string(d.join("results/screen_render/disks.csv")).unwrap();
    assert!(!disks.contains("by screen"), "{disks}");
}

/// A shard's manifest hashes the mesh files, and the merge refuses a mesh changed since.
#[test]
fn shards_hash_the_meshes_and_merge_refuses_a_changed_one() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A screen on the base where it hides nothing: inside the base link.
    let urdf = arm_with_screen(
        &Vector3::zeros(),
        r#"<mesh filename="box.stl" scale="0.1 0.1 0.1"/>"#,
    );
    std::fs::write(d.join("arm.urdf"), urdf).unwrap();
    copy_box(d, "box.stl");
    std::fs::write(
        d.join("screen.toml"),
        scenario_text("arm.urdf", "").replace("trials = 1", "trials = 2"),
    )
    .unwrap();
    let shards = [
        "results/screen_shards/shard-0-of-2",
        "results/screen_shards/shard-1-of-2",
    ];
    for k in ["0/2", "1/2"] {
        let (ok, _, stderr) = common::run_rig(d, &["scenario", "screen.toml", "--shard", k]);
        assert!(ok, "{stderr}");
    }
    let manifest = std::fs::read_to_string(d.join(shards[0]).join("shard.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&manifest).unwrap();
    let meshes = json["mesh_files"].as_array().expect("mesh_files");
    assert_eq!(meshes.len(), 1);
    assert!(
        meshes[0]["path"].as_str().unwrap().ends_with("/box.stl"),
        "{manifest}"
    );
    // The mesh changed since the shards ran.
    let stl = d.join("box.stl");
    let text = std::fs::read_to_string(&stl).unwrap();
    std::fs::write(&stl, text.replace("solid box", "solid boxes")).unwrap();
    let mut merge = vec!["merge"];
    merge.extend(shards);
    let (ok, _, stderr) = common::run_rig(d, &merge);
    assert!(!ok);
    assert!(
        stderr.contains("box.stl: not the file the shards ran: its sha256 is "),
        "{stderr}"
    );
    std::fs::write(&stl, text).unwrap();
    let (ok, _, stderr) = common::run_rig(d, &merge);
    assert!(ok, "{stderr}");
}

/// `rig synth` reads a bare URDF's meshes (relative to the URDF) unless `--meshes ignore`: a
/// mesh wall before the head's plates hides every view.
#[test]
fn synth_reads_meshes_unless_told_not_to() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let head = std::fs::read_to_string(common::head_urdf()).unwrap();
    let at = head.find("<link name=\"base_link\">").unwrap();
    let close = at + head[at..].find("</link>").unwrap();
    // The cube stretched to 0.01 × 20 × 20 m, 0.4 m before the head.
    let wall = r#"<collision><origin xyz="0.4 0 0"/><geometry><mesh filename="meshes/box.stl" scale="0.08 160 160"/></geometry></collision>"#;
    std::fs::write(
        d.join("walled.urdf"),
        format!("{}{wall}{}", &head[..close], &head[close..]),
    )
    .unwrap();
    let synth = |extra: &[&str]| {
        let mut args = vec![
            "synth",
            "--urdf",
            "walled.urdf",
            "--out",
            "w.csv",
            "--camera",
            "gaussian",
        ];
        args.extend(extra);
        common::run_rig(d, &args)
    };
    let (ok, _, stderr) = synth(&[]);
    assert!(!ok);
    assert!(
        stderr.contains(&format!(
            "walled.urdf: link 'base_link' collision 2: mesh 'meshes/box.stl': {}: cannot read: No such file or directory (os error 2); --meshes ignore skips meshes",
            Path::new("meshes/box.stl").display()
        )),
        "{stderr}"
    );
    copy_box(d, "meshes/box.stl");
    let (ok, _, stderr) = synth(&[]);
    assert!(!ok);
    assert!(
        stderr.contains("plate_left: 0 of 139 views measured")
            && stderr.contains("hidden by base_link"),
        "{stderr}"
    );
    let (ok, _, stderr) = synth(&["--meshes", "ignore"]);
    assert!(ok, "{stderr}");
    assert!(
        stderr.contains("note: walled.urdf: 1 mesh shape is kept in written URDFs but not used for physics or occlusion (--meshes ignore)"),
        "{stderr}"
    );
}
