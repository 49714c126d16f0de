use std::path::Path;

use super::*;

/// A URDF of `joints` (name, type, parent, child, extra XML inside the joint), every link
/// named once, the first joint's parent the root `base`.
fn urdf(joints: &[(&str, &str, &str, &str, &str)]) -> Robot {
    let mut links = vec!["base".to_string()];
    let mut text = String::from("<robot name=\"t\">\n");
    let mut body = String::new();
    for (name, kind, parent, child, extra) in joints {
        links.push(child.to_string());
        let limit = match *kind {
            "revolute" => {
                "<axis xyz=\"0 0 1\"/><limit lower=\"-2\" upper=\"2\" effort=\"10\" velocity=\"1\"/>"
            }
            "prismatic" => {
                "<axis xyz=\"0 1 0\"/><limit lower=\"0\" upper=\"0.04\" effort=\"10\" velocity=\"1\"/>"
            }
            _ => "",
        };
        body.push_str(&format!(
            "<joint name=\"{name}\" type=\"{kind}\"><parent link=\"{parent}\"/><child link=\"{child}\"/><origin xyz=\"0.1 0 0.1\" rpy=\"0 1.5707963267948966 0\"/>{limit}{extra}</joint>\n"
        ));
    }
    for l in links {
        text.push_str(&format!("<link name=\"{l}\"/>\n"));
    }
    text.push_str(&body);
    text.push_str("</robot>\n");
    crate::model::urdf::parse(&text, "t.urdf").unwrap()
}

/// Seven revolute joints from `base` to `link7`.
fn arm7() -> Vec<(
    &'static str,
    &'static str,
    &'static str,
    &'static str,
    &'static str,
)> {
    vec![
        ("j1", "revolute", "base", "link1", ""),
        ("j2", "revolute", "link1", "link2", ""),
        ("j3", "revolute", "link2", "link3", ""),
        ("j4", "revolute", "link3", "link4", ""),
        ("j5", "revolute", "link4", "link5", ""),
        ("j6", "revolute", "link5", "link6", ""),
        ("j7", "revolute", "link6", "link7", ""),
    ]
}

fn end_name(r: &Robot) -> String {
    r.link(end::arm_end(r).unwrap()).name.clone()
}

#[test]
fn a_hand_with_mimic_fingers_or_two_fingers_ends_the_arm_at_the_hand() {
    for mimic in ["<mimic joint=\"f1\"/>", ""] {
        let mut j = arm7();
        j.push(("j8", "fixed", "link7", "link8", ""));
        j.push(("hand_joint", "fixed", "link8", "hand", ""));
        j.push(("f1", "prismatic", "hand", "left", ""));
        j.push(("f2", "prismatic", "hand", "right", mimic));
        let r = urdf(&j);
        assert_eq!(end_name(&r), "hand", "mimic: {mimic}");
        let hand = end::hand_joints(&r);
        let names: Vec<&str> = (r.indexed_joints())
            .filter(|(i, _)| hand[i.get()])
            .map(|(_, j)| j.name.as_str())
            .collect();
        assert_eq!(names, ["f1", "f2"]);
    }
}

#[test]
fn a_tools_short_prismatic_axis_is_not_the_arms() {
    let mut j = arm7();
    j.push(("flange_joint", "fixed", "link7", "flange", ""));
    j.push(("needle_joint", "prismatic", "flange", "needle", ""));
    assert_eq!(end_name(&urdf(&j)), "flange");
}

#[test]
fn fixed_frames_are_followed_while_one_leads_farthest() {
    // flange -> tool0: one way on.
    let mut j = arm7();
    j.push(("flange_joint", "fixed", "link7", "flange", ""));
    j.push(("tool_joint", "fixed", "flange", "tool0", ""));
    assert_eq!(end_name(&urdf(&j)), "tool0");
    // ee_link and tool0 side by side: the arm ends where they part.
    let mut j = arm7();
    j.push(("ee_joint", "fixed", "link7", "ee_link", ""));
    j.push(("tool_joint", "fixed", "link7", "tool0", ""));
    assert_eq!(end_name(&urdf(&j)), "link7");
    // A camera frame beside a longer chain: the longer.
    let mut j = arm7();
    j.push(("cam_joint", "fixed", "link7", "camera", ""));
    j.push(("ee_joint", "fixed", "link7", "ee", ""));
    j.push(("tcp_joint", "fixed", "ee", "tcp", ""));
    assert_eq!(end_name(&urdf(&j)), "tcp");
}

#[test]
fn two_arms_from_one_torso_are_arms_not_a_hand() {
    let r = urdf(&[
        ("waist", "revolute", "base", "torso", ""),
        ("l1", "revolute", "torso", "l_link1", ""),
        ("l2", "revolute", "l_link1", "l_link2", ""),
        ("l3", "revolute", "l_link2", "l_link3", ""),
        ("r1", "revolute", "torso", "r_link1", ""),
        ("r2", "revolute", "r_link1", "r_link2", ""),
        ("r3", "revolute", "r_link2", "r_link3", ""),
    ]);
    assert!(end::hand_joints(&r).iter().all(|h| !h));
    assert_eq!(end_name(&r), "l_link3");
}

#[test]
fn given_links_are_checked_and_the_known_ones_listed() {
    let mut j = arm7();
    j.push(("hand_joint", "fixed", "link7", "hand", ""));
    j.push(("f1", "prismatic", "hand", "left", ""));
    j.push(("f2", "prismatic", "hand", "right", "<mimic joint=\"f1\"/>"));
    let r = urdf(&j);
    let err = set_up(&r, Some("nowhere"), InitInstrument::Tracker).unwrap_err();
    assert_eq!(
        err.to_string(),
        "the robot has no link 'nowhere'; the links a joint moves are: 'link1', 'link2', 'link3', 'link4', 'link5', 'link6', 'link7', 'hand', 'left'"
    );
    assert!(matches!(
        set_up(&r, Some("base"), InitInstrument::Tracker),
        Err(InitError::Unmoved { .. })
    ));
    assert!(matches!(
        set_up(&r, Some("right"), InitInstrument::Tracker),
        Err(InitError::MovedByMimic { joint, leader, .. }) if joint == "f2" && leader == "f1"
    ));
    let rigid = urdf(&[("weld", "fixed", "base", "plate", "")]);
    assert!(matches!(
        set_up(&rigid, None, InitInstrument::Tracker),
        Err(InitError::NoMovableJoint { .. })
    ));
}

fn shipped(name: &str) -> Robot {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("urdf")
        .join(name);
    crate::model::urdf::load(&path).unwrap()
}

#[test]
fn the_target_sits_off_every_axis_its_normal_along_the_last_one() {
    for (name, instrument) in [
        ("arm6.urdf", InitInstrument::Tracker),
        ("scara.urdf", InitInstrument::Tracker),
        ("scara.urdf", InitInstrument::Camera),
    ] {
        let r = shipped(name);
        let s = set_up(&r, None, instrument).unwrap();
        assert_eq!(s.link, "tool0", "{name}");
        assert!(
            s.placed.nearest_axis.1 >= MIN_AXIS_DISTANCE_M,
            "{name}: {s:?}"
        );
        // The normal lies along the last joint's axis, in the link's frame.
        let link = r.link_index(&s.link).unwrap();
        let poses = r.root_from_links(&r.home());
        let m = r.last_movable_of_link(link).unwrap();
        let j = r.movable_joint(m);
        let frame = poses[r.joint_links(j).0] * r.joint(j).parent_from_joint;
        let axis = poses[link].rotation.inverse() * frame.rotation * r.movable_axis(m).into_inner();
        let [roll, pitch, yaw] = s.placed.rpy_rad;
        let normal =
            nalgebra::UnitQuaternion::from_euler_angles(roll, pitch, yaw) * nalgebra::Vector3::z();
        assert!(
            (normal.dot(&axis).abs() - 1.0).abs() < 1e-12,
            "{name}: {normal} {axis}"
        );
        // Across the last axis by the stated amount.
        let c = (poses[link].inverse() * nalgebra::Point3::from(frame.translation.vector)).coords;
        let off = s.placed.xyz_m - c;
        let across = (off - axis * axis.dot(&off)).norm();
        assert!(
            (across - s.placed.across_m).abs() < 1e-9,
            "{name}: {across}"
        );
        let expected = if r.dof() > MAX_JOINT_PLAN_JOINTS {
            PlanChoice::VisiblePoses
        } else {
            PlanChoice::VisibleJoints
        };
        assert_eq!(s.plan, expected, "{name}");
    }
}

#[test]
fn the_text_is_toml_with_every_choice_and_a_comment_before_each_key() {
    let r = shipped("arm6.urdf");
    let s = set_up(&r, None, InitInstrument::Tracker).unwrap();
    let inv = Invocation {
        command: "rig init arm6.urdf --tracker",
        robot_in_file: "../urdf/arm6.urdf",
        name: "arm6_tracker",
        trials: 7,
        meshes_ignored: false,
        packages: vec![("my pkg".into(), "meshes".into())],
    };
    let text = scenario_text(&s, &inv);
    let t: toml::Table = text.parse().unwrap();
    assert_eq!(t["trials"].as_integer(), Some(7));
    assert_eq!(t["robot"].as_str(), Some("../urdf/arm6.urdf"));
    assert_eq!(t["packages"]["my pkg"].as_str(), Some("meshes"));
    assert_eq!(t["nongeometric"]["preset"].as_str(), Some("derived"));
    assert_eq!(t["plan"]["kind"].as_str(), Some("poses"));
    assert_eq!(t["targets"][0]["link"].as_str(), Some("tool0"));
    assert_eq!(t["targets"][0]["kind"].as_str(), Some("reflector"));
    assert!(t["tracker"]["distance_mm"].as_float().unwrap() >= 2000.0);
    let methods: Vec<&str> = (t["methods"].as_array().unwrap().iter())
        .map(|m| m.as_str().unwrap())
        .collect();
    assert_eq!(methods, ["refined", "compensated"]);
    // Every line at most 100 characters; every choice but name, description and seed has its
    // comment just above (after a table header, the comment follows it).
    let lines: Vec<&str> = text.lines().collect();
    for (i, l) in lines.iter().enumerate() {
        assert!(l.chars().count() <= 100, "{l}");
        let plain = [
            "name =",
            "description =",
            "seed =",
            "link =",
            "kind = \"reflector\"",
        ];
        let is_key = l.contains(" = ") && !l.starts_with('#') && !l.starts_with('"');
        let explained = lines[..i].last().is_some_and(|p| p.starts_with('#'));
        let follows = lines[..i].iter().rev().take(3).any(|p| p.starts_with('#'));
        if is_key && !plain.iter().any(|p| l.starts_with(p)) && !l.starts_with("my") {
            assert!(explained || follows, "no comment before {l}");
        }
    }
    // The text loads once its robot is where it says.
    let here = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join("x.toml");
    let no_packages = text.replace("\"my pkg\" = \"meshes\"", "");
    let set = check_loads(&no_packages, &here).unwrap();
    assert_eq!(set.points[0].trials, 7);
}

#[test]
fn paths_and_names_for_the_file() {
    let rel = |d: &str, f: &str| relative_path(Path::new(d), Path::new(f));
    assert_eq!(
        rel("/a/b/scenarios", "/a/b/urdf/ur5/ur5.urdf").as_deref(),
        Some("../urdf/ur5/ur5.urdf")
    );
    assert_eq!(rel("/a/b", "/a/b/r.urdf").as_deref(), Some("r.urdf"));
    assert_eq!(rel("/x/y/z", "/r.urdf").as_deref(), Some("../../../r.urdf"));
    assert_eq!(plain_name_from("ur5_tracker"), "ur5_tracker");
    assert_eq!(plain_name_from("my robot"), "my_robot");
    assert_eq!(plain_name_from("_x"), "robot__x");
    assert!(crate::check::plain_name(&plain_name_from("ü ß/..")).is_ok());
}
