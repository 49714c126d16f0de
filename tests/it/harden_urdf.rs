//! Bad URDFs at the boundary (issue 10): every one is refused with an error that names the file,
//! the line and column, the link or joint and the element or attribute at fault, so that nothing
//! downstream (colliders, physics, the CPC conversion, writing URDF back) sees a bad value; and
//! every robot the boundary accepts writes a URDF that reads back.

use std::path::Path;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rig::model::robot::{JointKind, Robot, RobotError, Shape};
use rig::model::urdf::{UrdfError, parse};

use crate::common;

const SHIPPED: [&str; 3] = ["iis_head", "scara", "arm6"];

fn shipped_text(name: &str) -> String {
    std::fs::read_to_string(common::crate_path(&format!("urdf/{name}.urdf"))).unwrap()
}

fn head() -> String {
    shipped_text("iis_head")
}

/// Replaces the first `from` that follows each of `anchors` in turn; returns the new text and
/// the byte offset of the replacement.
fn edit(text: &str, anchors: &[&str], from: &str, to: &str) -> (String, usize) {
    let mut at = 0;
    for a in anchors {
        at += text[at..]
            .find(a)
            .unwrap_or_else(|| panic!("anchor {a:?} not found"));
    }
    let i = at
        + text[at..]
            .find(from)
            .unwrap_or_else(|| panic!("{from:?} not found after the anchors"));
    (format!("{}{to}{}", &text[..i], &text[i + from.len()..]), i)
}

/// Line and column (1-based, characters) of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset];
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    (
        before.matches('\n').count() + 1,
        before[start..].chars().count() + 1,
    )
}

/// The position, as the error shows it, of the first `needle` in `text`.
fn position_of(text: &str, file: &str, needle: &str) -> String {
    let (l, c) = line_col(text, text.find(needle).expect("needle in text"));
    format!("{file}:{l}:{c}")
}

fn error(text: &str, file: &str) -> UrdfError {
    match parse(text, file) {
        Ok(_) => panic!("{file} was accepted"),
        Err(e) => e,
    }
}

fn message(text: &str, file: &str) -> String {
    error(text, file).to_string()
}

/// Asserts that `msg` contains every one of `parts`.
#[track_caller]
fn names(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "{p:?} missing from: {msg}");
    }
}

// ---------------------------------------------------------------------------------------------
// 1. Geometry

#[test]
fn negative_cylinder_radius_is_refused_naming_link_and_collision() {
    let text = head();
    let (bad, _) = edit(
        &text,
        &["<link name=\"pan_link\">", "<collision>"],
        "radius=\"0.04\"",
        "radius=\"-0.04\"",
    );
    let e = error(&bad, "neg.urdf");
    let msg = e.to_string();
    let at = position_of(&bad, "neg.urdf", "<link name=\"pan_link\">");
    assert!(
        msg.starts_with(&format!(
            "{at}: link 'pan_link': collision 1 <cylinder> radius is -0.04 m"
        )),
        "{msg}"
    );
    assert!(matches!(
        e.robot_error(),
        Some(RobotError::BadLink { link, .. }) if link == "pan_link"
    ));
}

#[test]
fn every_shape_size_must_be_finite_positive_and_bounded() {
    let text = head();
    let cases = [
        // (link, part, from, to, expected fragment)
        (
            "tilt_link",
            "<visual>",
            "size=\"0.06 0.34 0.03\"",
            "size=\"0.06 0 0.03\"",
            "visual 1 <box> size (y) is 0 m",
        ),
        (
            "tilt_link",
            "<collision>",
            "size=\"0.06 0.34 0.03\"",
            "size=\"0.06 0.34 -1e-3\"",
            "collision 1 <box> size (z) is -0.001 m",
        ),
        (
            "tilt_link",
            "<collision>",
            "size=\"0.06 0.34 0.03\"",
            "size=\"2e4 0.34 0.03\"",
            "collision 1 <box> size (x) is 20000 m; it must be finite, > 0 and at most 10000 m",
        ),
        (
            "pan_link",
            "<visual>",
            "length=\"0.12\"",
            "length=\"0\"",
            "visual 1 <cylinder> length is 0 m",
        ),
        (
            "pan_link",
            "<collision>",
            "<cylinder radius=\"0.04\" length=\"0.12\"/>",
            "<sphere radius=\"-1\"/>",
            "collision 1 <sphere> radius is -1 m",
        ),
        (
            "pan_link",
            "<collision>",
            "<cylinder radius=\"0.04\" length=\"0.12\"/>",
            "<capsule radius=\"0\" length=\"0.1\"/>",
            "collision 1 <capsule> radius is 0 m",
        ),
        (
            "pan_link",
            "<collision>",
            "<cylinder radius=\"0.04\" length=\"0.12\"/>",
            "<capsule radius=\"0.01\" length=\"-0.1\"/>",
            "collision 1 <capsule> length is -0.1 m; it must be finite, ≥ 0",
        ),
        (
            "pan_link",
            "<collision>",
            "<cylinder radius=\"0.04\" length=\"0.12\"/>",
            "<mesh filename=\"none.stl\" scale=\"1 0 1\"/>",
            "collision 1 <mesh> scale (y) is 0",
        ),
    ];
    for (link, part, from, to, expected) in cases {
        let (bad, _) = edit(&text, &[&format!("<link name=\"{link}\">"), part], from, to);
        let msg = message(&bad, "shape.urdf");
        let at = position_of(&bad, "shape.urdf", &format!("<link name=\"{link}\">"));
        names(&msg, &[&format!("{at}: link '{link}': "), expected]);
    }
    // Non-finite sizes are refused where they are read, at the attribute.
    let (bad, i) = edit(
        &text,
        &["<link name=\"pan_link\">", "<collision>"],
        "radius=\"0.04\"",
        "radius=\"NaN\"",
    );
    let (l, c) = line_col(&bad, i);
    let msg = message(&bad, "nan.urdf");
    assert_eq!(
        msg,
        format!(
            "nan.urdf:{l}:{c}: link 'pan_link', collision 1: <cylinder> radius: 'NaN' is not finite"
        )
    );
    // A capsule of length 0 (a sphere) is fine.
    let (ok, _) = edit(
        &text,
        &["<link name=\"pan_link\">", "<collision>"],
        "<cylinder radius=\"0.04\" length=\"0.12\"/>",
        "<capsule radius=\"0.04\" length=\"0\"/>",
    );
    parse(&ok, "capsule.urdf").unwrap();
}

// ---------------------------------------------------------------------------------------------
// 2. Origins

#[test]
fn origins_must_be_finite_and_within_range() {
    let text = head();
    // A joint origin of 1e308 m: refused naming the joint, the element and the coordinate.
    let (bad, _) = edit(
        &text,
        &["<joint name=\"tilt\""],
        "xyz=\"0 0 0.15\"",
        "xyz=\"0 1e308 0.15\"",
    );
    let msg = message(&bad, "o.urdf");
    let at = position_of(&bad, "o.urdf", "<joint name=\"tilt\"");
    assert_eq!(
        msg,
        format!(
            "{at}: joint 'tilt': <origin> xyz (y) is 1e308 m; it must be finite and at most 10000 m in magnitude"
        )
    );
    for (part, expected) in [
        (
            "<inertial>",
            "link 'tilt_link': <inertial> <origin> xyz (z) is -20000 m",
        ),
        (
            "<visual>",
            "link 'tilt_link': visual 1 <origin> xyz (z) is -20000 m",
        ),
        (
            "<collision>",
            "link 'tilt_link': collision 1 <origin> xyz (z) is -20000 m",
        ),
    ] {
        let (bad, _) = edit(
            &text,
            &["<link name=\"tilt_link\">", part],
            "xyz=\"0 0 0.015\"",
            "xyz=\"0 0 -2e4\"",
        );
        let msg = message(&bad, "o.urdf");
        let at = position_of(&bad, "o.urdf", "<link name=\"tilt_link\">");
        assert!(msg.starts_with(&format!("{at}: {expected}")), "{msg}");
    }
    // Joint origins within range that add up beyond it along a chain.
    let mut far = text.clone();
    for joint in ["table_x", "table_y", "pan"] {
        let anchor = format!("<joint name=\"{joint}\"");
        let i = far.find(&anchor).unwrap();
        let o = i + far[i..].find("<origin xyz=\"").unwrap() + "<origin xyz=\"".len();
        let e = o + far[o..].find('"').unwrap();
        far.replace_range(o..e, "0 0 4000");
    }
    let at = position_of(&far, "far.urdf", "<joint name=\"pan\"");
    assert_eq!(
        message(&far, "far.urdf"),
        format!(
            "{at}: joint 'pan' puts link 'pan_link' up to 12000.3 m from the root link 'base_link' (the joint origins and prismatic ranges along its chain add up to that); the rig allows at most 10000 m"
        )
    );
    // rpy must be finite: refused at the attribute.
    for value in ["0 inf 0", "0 0 NaN", "0 1e400 0"] {
        let (bad, i) = edit(
            &text,
            &["<joint name=\"tilt\""],
            "rpy=\"0 0 0\"",
            &format!("rpy=\"{value}\""),
        );
        let (l, c) = line_col(&bad, i);
        let msg = message(&bad, "rpy.urdf");
        names(
            &msg,
            &[
                &format!("rpy.urdf:{l}:{c}: joint 'tilt': <origin> rpy: '"),
                "is not finite",
            ],
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 3. Joint limits

#[test]
fn joint_limits_must_be_finite_ordered_and_bounded() {
    let text = head();
    let tilt = ["<joint name=\"tilt\""];
    let limit = "<limit lower=\"-0.7853981633974483\" upper=\"0.7853981633974483\" effort=\"20\" velocity=\"1.5\"/>";
    let cases = [
        (
            "lower=\"1\" upper=\"-1\" effort=\"20\" velocity=\"1.5\"",
            "has an empty or inverted range (lower limit 1, upper limit -1)",
        ),
        (
            "lower=\"-1\" upper=\"13\" effort=\"20\" velocity=\"1.5\"",
            "<limit> upper is 13 rad; it must be finite, ≥ -12.5664 and at most 12.5664 rad",
        ),
        (
            "lower=\"-1\" upper=\"1\" effort=\"-20\" velocity=\"1.5\"",
            "<limit> effort is -20 N·m; it must be finite, ≥ 0",
        ),
        (
            "lower=\"-1\" upper=\"1\" effort=\"20\" velocity=\"2e9\"",
            "<limit> velocity is 2e9 rad/s; it must be finite, ≥ 0 and at most 1e9 rad/s",
        ),
    ];
    for (attrs, expected) in cases {
        let (bad, _) = edit(&text, &tilt, limit, &format!("<limit {attrs}/>"));
        let msg = message(&bad, "l.urdf");
        let at = position_of(&bad, "l.urdf", "<joint name=\"tilt\"");
        names(&msg, &[&format!("{at}: joint 'tilt'"), expected]);
    }
    // Prismatic limits have their own bound.
    let (bad, _) = edit(
        &text,
        &["<joint name=\"table_x\""],
        "upper=\"0.15\"",
        "upper=\"150\"",
    );
    names(
        &message(&bad, "p.urdf"),
        &["joint 'table_x': <limit> upper is 150 m; it must be finite, ≥ -100 and at most 100 m"],
    );
    // velocity="NaN" (accepted before, and unreadable once written) is refused where it is read.
    let (bad, i) = edit(&text, &tilt, "velocity=\"1.5\"", "velocity=\"NaN\"");
    let (l, c) = line_col(&bad, i);
    assert_eq!(
        message(&bad, "v.urdf"),
        format!("v.urdf:{l}:{c}: joint 'tilt': <limit> velocity: 'NaN' is not finite")
    );
    // Velocity 0 still means "not given".
    let (ok, _) = edit(&text, &tilt, "velocity=\"1.5\"", "velocity=\"0\"");
    let robot = parse(&ok, "zero.urdf").unwrap();
    let m = robot.movable_index_by_name("tilt").unwrap();
    assert_eq!(robot.movable(m).kind.limits().unwrap().velocity, 0.0);
}

#[test]
fn a_continuous_joints_limit_is_checked_too() {
    let text = shipped_text("arm6");
    let anchor = "<joint name=\"wrist_3\"";
    let joint = &text[text.find(anchor).unwrap()..];
    let joint = &joint[..joint.find("</joint>").unwrap()];
    let with_limit = |attrs: &str| {
        let replaced = if joint.contains("<limit") {
            let s = joint.find("<limit").unwrap();
            let e = s + joint[s..].find("/>").unwrap() + 2;
            format!("{}<limit {attrs}/>{}", &joint[..s], &joint[e..])
        } else {
            common::edited(joint, &[("<axis", &format!("<limit {attrs}/><axis"))])
        };
        text.replace(joint, &replaced)
    };
    let msg = message(&with_limit("effort=\"1\" velocity=\"-2\""), "c.urdf");
    let at = position_of(&text, "c.urdf", anchor);
    names(
        &msg,
        &[&format!(
            "{at}: joint 'wrist_3': <limit> velocity is -2 rad/s"
        )],
    );
    let msg = message(&with_limit("effort=\"inf\" velocity=\"2\""), "c.urdf");
    names(
        &msg,
        &["joint 'wrist_3'", "<limit> effort: 'inf' is not finite"],
    );
    parse(&with_limit("effort=\"3\" velocity=\"2\""), "c.urdf").unwrap();
}

// ---------------------------------------------------------------------------------------------
// 4. Inertials

#[test]
fn masses_and_inertias_must_be_physical() {
    let text = head();
    let tilt = ["<link name=\"tilt_link\">", "<inertial>"];
    let at = |bad: &str| position_of(bad, "m.urdf", "<link name=\"tilt_link\">");
    for (from, to, expected) in [
        (
            "<mass value=\"1.0\"/>",
            "<mass value=\"-1\"/>",
            "<inertial> <mass> value is -1 kg; it must be finite, ≥ 0 and at most 1000000 kg",
        ),
        (
            "<mass value=\"1.0\"/>",
            "<mass value=\"2e6\"/>",
            "<inertial> <mass> value is 2000000 kg",
        ),
        (
            "ixx=\"0.00970833\"",
            "ixx=\"-0.00970833\"",
            "<inertial> <inertia> is not positive semi-definite: its principal moments are -0.00970833",
        ),
        (
            "ixy=\"0\"",
            "ixy=\"0.5\"",
            "<inertial> <inertia> is not positive semi-definite",
        ),
        (
            "ixx=\"0.00970833\" ixy=\"0\" ixz=\"0\" iyy=\"0.000375\" iyz=\"0\" izz=\"0.00993333\"",
            "ixx=\"9e5\" ixy=\"0\" ixz=\"0\" iyy=\"9e5\" iyz=\"9e5\" izz=\"9e5\"",
            "<inertial> <inertia> has a principal moment of 1800000 kg·m²",
        ),
    ] {
        let (bad, _) = edit(&text, &tilt, from, to);
        let msg = message(&bad, "m.urdf");
        names(
            &msg,
            &[&format!("{}: link 'tilt_link': {expected}", at(&bad))],
        );
    }
    // A massless link's inertia is checked too, though the rig drops it.
    let (bad, _) = edit(&text, &tilt, "<mass value=\"1.0\"/>", "<mass value=\"0\"/>");
    let (bad, _) = edit(&bad, &tilt, "iyy=\"0.000375\"", "iyy=\"-1\"");
    names(
        &message(&bad, "m.urdf"),
        &["link 'tilt_link'", "not positive semi-definite"],
    );
    // Non-finite values are refused at the attribute.
    for (from, to, expected) in [
        (
            "value=\"1.0\"",
            "value=\"NaN\"",
            "<mass> value: 'NaN' is not finite",
        ),
        (
            "value=\"1.0\"",
            "value=\"-inf\"",
            "<mass> value: '-inf' is not finite",
        ),
        (
            "izz=\"0.00993333\"",
            "izz=\"nan\"",
            "<inertia> izz: 'nan' is not finite",
        ),
    ] {
        let (bad, i) = edit(&text, &tilt, from, to);
        let (l, c) = line_col(&bad, i);
        assert_eq!(
            message(&bad, "m.urdf"),
            format!("m.urdf:{l}:{c}: link 'tilt_link', <inertial>: {expected}")
        );
    }
}

#[test]
fn a_negative_inertia_no_longer_reaches_the_physics() {
    // Issue 10: this made physics report "diverged ... at joint 'verge_right'"; now the URDF is
    // refused, naming the link whose inertia is wrong.
    let text = head();
    let (bad, _) = edit(
        &text,
        &["<link name=\"tilt_link\">", "<inertial>"],
        "iyy=\"0.000375\"",
        "iyy=\"-0.000375\"",
    );
    let msg = message(&bad, "tilt.urdf");
    names(
        &msg,
        &[
            "tilt.urdf:",
            "link 'tilt_link'",
            "<inertia> is not positive semi-definite",
        ],
    );
    assert!(!msg.contains("verge_right"), "{msg}");
}

// ---------------------------------------------------------------------------------------------
// 5. Dynamics

#[test]
fn damping_and_friction_must_be_finite_and_non_negative() {
    let text = head();
    let pan = ["<joint name=\"pan\""];
    for (from, to, expected) in [
        (
            "damping=\"0.5\"",
            "damping=\"-0.5\"",
            "<dynamics> damping is -0.5; it must be finite, ≥ 0 and at most 1e9",
        ),
        (
            "friction=\"0.05\"",
            "friction=\"-1e-3\"",
            "<dynamics> friction is -0.001",
        ),
        (
            "friction=\"0.05\"",
            "friction=\"1e12\"",
            "<dynamics> friction is 1e12",
        ),
    ] {
        let (bad, _) = edit(&text, &pan, from, to);
        let at = position_of(&bad, "d.urdf", "<joint name=\"pan\"");
        names(
            &message(&bad, "d.urdf"),
            &[&format!("{at}: joint 'pan': {expected}")],
        );
    }
    let (bad, i) = edit(&text, &pan, "damping=\"0.5\"", "damping=\"NaN\"");
    let (l, c) = line_col(&bad, i);
    assert_eq!(
        message(&bad, "d.urdf"),
        format!("d.urdf:{l}:{c}: joint 'pan': <dynamics> damping: 'NaN' is not finite")
    );
}

// ---------------------------------------------------------------------------------------------
// 6. Names

#[test]
fn joints_may_not_take_the_measurement_files_column_names() {
    let text = head();
    for name in ["x", "group", "test", "qw", "sample", "end", "cov_xx_m2"] {
        assert!(rig::model::robot::is_reserved_name(name));
        let bad = common::edited(&text, &[("name=\"tilt\"", &format!("name=\"{name}\""))]);
        let msg = message(&bad, "r.urdf");
        let at = position_of(&bad, "r.urdf", &format!("<joint name=\"{name}\""));
        assert!(
            msg.starts_with(&format!("{at}: joint name '{name}' is a column name")),
            "{msg}"
        );
    }
    // Fixed joints too: the rule does not depend on the joint's type.
    let bad = common::edited(&text, &[("name=\"plate_left_mount\"", "name=\"z\"")]);
    names(
        &message(&bad, "r.urdf"),
        &["joint name 'z' is a column name"],
    );
}

#[test]
fn names_must_be_non_empty_and_fit_the_measurement_file() {
    let text = head();
    let msg = message(
        &common::edited(&text, &[("<link name=\"pan_link\">", "<link name=\"\">")]),
        "n.urdf",
    );
    names(&msg, &["n.urdf:", "link number 4 has an empty name"]);
    let msg = message(
        &common::edited(&text, &[("name=\"tilt\"", "name=\"\"")]),
        "n.urdf",
    );
    names(&msg, &["joint number 4 has an empty name"]);
    for (name, expected) in [
        ("ti,lt", "contains ','"),
        (" tilt", "has whitespace at its start or end"),
        ("#tilt", "starts with '#'"),
        ("ti=lt", "contains '='"),
    ] {
        let bad = common::edited(&text, &[("name=\"tilt\"", &format!("name=\"{name}\""))]);
        let msg = message(&bad, "n.urdf");
        names(&msg, &[&format!("joint name '{name}' {expected}")]);
    }
}

#[test]
fn the_measurement_frame_names_are_reserved() {
    let text = head();
    // A link of that name that is not the rig's empty root.
    let bad = common::edited_everywhere(&text, &[("\"tilt_link\"", "\"measurement_frame\"")]);
    let msg = message(&bad, "mf.urdf");
    let at = position_of(&bad, "mf.urdf", "<link name=\"measurement_frame\"");
    assert!(
        msg.starts_with(&format!("{at}: link name 'measurement_frame' is reserved")),
        "{msg}"
    );
    let bad = common::edited(
        &text,
        &[(
            "name=\"plate_left_mount\"",
            "name=\"measurement_frame_mount\"",
        )],
    );
    names(
        &message(&bad, "mf.urdf"),
        &["joint name 'measurement_frame_mount' is reserved"],
    );
    let bad = common::edited(
        &text,
        &[("name=\"plate_left_mount\"", "name=\"measurement_frame\"")],
    );
    names(
        &message(&bad, "mf.urdf"),
        &["joint name 'measurement_frame' is reserved"],
    );
}

#[test]
fn a_true_urdf_in_its_measurement_frame_reads_back_and_moves_again() {
    // What `rig synth` writes as *_true.urdf: the robot on a measurement_frame root.
    let head = common::robot("iis_head");
    let w1 = Isometry3::from_parts(
        Translation3::new(1.0, -0.5, 0.2),
        UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
    );
    let framed = head.in_measurement_frame(&w1).unwrap();
    let text = rig::model::urdf::to_string(&framed).unwrap();
    let back = parse(&text, "true.urdf").unwrap();
    assert_eq!(back.link(back.root()).name, "measurement_frame");
    // Placing it in a second frame composes the mounts instead of adding a second one.
    let w2 = Isometry3::from_parts(
        Translation3::new(0.0, 2.0, 0.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 1.0),
    );
    let twice = back.in_measurement_frame(&w2).unwrap();
    assert_eq!(twice.links().len(), head.links().len() + 1);
    let q = head.home();
    let end = head.link_index("plate_left").unwrap();
    let expected = w2 * w1 * head.root_from_links(&q)[end];
    let got = twice.root_from_links(&q)[twice.link_index("plate_left").unwrap()];
    let d = expected.inverse() * got;
    assert!(
        d.translation.vector.norm() < 1e-12 && d.rotation.angle() < 1e-12,
        "{d}"
    );
}

// ---------------------------------------------------------------------------------------------
// 7. Well-formedness and urdf-rs's own errors

#[test]
fn only_one_robot_element_and_nothing_else_is_accepted() {
    let text = head();
    let msg = message(&format!("garbage\n{text}"), "g.urdf");
    assert_eq!(
        msg,
        "g.urdf:1:1: not a well-formed URDF document: text before the <robot> element"
    );
    let second = format!("{text}\n<robot name=\"b\"/>\n");
    let msg = message(&second, "two.urdf");
    let (l, c) = line_col(&second, second.rfind("<robot").unwrap());
    assert_eq!(
        msg,
        format!(
            "two.urdf:{l}:{c}: not a well-formed URDF document: a second root element <robot> after </robot>: a URDF holds one <robot>"
        )
    );
    let msg = message(&format!("{text}\ntrailing"), "t.urdf");
    names(&msg, &["t.urdf:", "text after the </robot> element"]);
    let msg = message("<?xml version=\"1.0\"?>\n<model name=\"m\"/>", "m.urdf");
    assert_eq!(
        msg,
        "m.urdf:2:1: not a well-formed URDF document: the root element is <model>, not <robot>"
    );
    for empty in ["", "   \n", "<?xml version=\"1.0\"?>\n<!-- nothing -->\n"] {
        let msg = message(empty, "e.urdf");
        names(&msg, &["e.urdf:", "no <robot> element"]);
    }
}

#[test]
fn xml_errors_give_line_and_column() {
    let text = head();
    // A tag that is never closed.
    let cut = &text[..text.find("</robot>").unwrap()];
    let msg = message(cut, "cut.urdf");
    let (l, c) = line_col(cut, cut.len());
    names(
        &msg,
        &[&format!(
            "cut.urdf:{l}:{c}: not a well-formed URDF document: the document ends inside <robot> (opened at line 5, column 1)"
        )],
    );
    // A mismatched end tag.
    let (bad, _) = edit(&text, &["<joint name=\"tilt\""], "</joint>", "</link>");
    let msg = message(&bad, "mis.urdf");
    let (l, _) = line_col(
        &bad,
        bad.find("</link>\n  <link name=\"tilt_link\"").unwrap(),
    );
    names(&msg, &[&format!("mis.urdf:{l}:"), "</joint>", "</link>"]);
    // An unterminated attribute, and a stray '<'.
    for (bad_text, needle) in [
        (
            common::edited(&text, &[("<axis xyz=\"0 1 0\"/>", "<axis xyz=\"0 1 0/>")]),
            "<axis xyz=\"0 1 0/>",
        ),
        (
            common::edited(
                &text,
                &[("<axis xyz=\"0 1 0\"/>", "<axis xyz=\"0 1 0\"/ <")],
            ),
            "<axis xyz=\"0 1 0\"/ <",
        ),
    ] {
        let msg = message(&bad_text, "x.urdf");
        let (l, _) = line_col(&bad_text, bad_text.find(needle).unwrap());
        assert!(msg.starts_with("x.urdf:"), "{msg}");
        assert!(msg.contains("not a well-formed URDF document"), "{msg}");
        let line: usize = msg.split(':').nth(1).unwrap().parse().unwrap();
        assert!(line >= l, "line {line} before the fault at {l}: {msg}");
    }
    // Text inside a URDF element: placed at its first character.
    let (bad, i) = edit(&text, &["<joint name=\"tilt\""], "<axis", "oops<axis");
    let (l, c) = line_col(&bad, i);
    assert_eq!(
        message(&bad, "txt.urdf"),
        format!(
            "txt.urdf:{l}:{c}: not a well-formed URDF document: joint 'tilt': text inside <joint>, which holds only elements and attributes"
        )
    );
    // An unbound namespace prefix (urdf-rs's XML parser finds it, and gives its position).
    let (bad, i) = edit(
        &text,
        &["<joint name=\"tilt\""],
        "<axis xyz",
        "<axis foo:bar=\"1\" xyz",
    );
    let (l, _) = line_col(&bad, i);
    let msg = message(&bad, "ns.urdf");
    assert!(
        msg.starts_with(&format!("ns.urdf:{l}:")) && msg.contains("Unbound namespace prefix"),
        "{msg}"
    );
    // An entity the document does not define (entities are never expanded).
    let (bad, i) = edit(
        &text,
        &["<joint name=\"tilt\""],
        "xyz=\"0 1 0\"",
        "xyz=\"0 1 &w;\"",
    );
    let (l, c) = line_col(&bad, i);
    let msg = message(&bad, "ent.urdf");
    assert!(
        msg.starts_with(&format!(
            "ent.urdf:{l}:{c}: not a well-formed URDF document: joint 'tilt': <axis>: xyz: "
        )) && msg.contains("`w`"),
        "{msg}"
    );
    // No parser internals in any message.
    for bad_text in [
        "<robot",
        "<robot name=\"a\"><link name=\"a\">hello</link></robot>",
        "<robot name=\"a\"><link name=\"a\"/><joint name=\"j\" type=\"fixed\"><parent link=\"a\"/>text<child link=\"a\"/></joint></robot>",
    ] {
        let msg = message(bad_text, "i.urdf");
        assert!(msg.starts_with("i.urdf:1:"), "{msg}");
        for internal in ["XmlEvent", "Token", "token", "::"] {
            assert!(!msg.contains(internal), "{msg}");
        }
    }
}

#[test]
fn malformed_numbers_and_structure_are_placed_exactly() {
    let text = head();
    let tilt = ["<joint name=\"tilt\""];
    for (from, to, expected) in [
        (
            "xyz=\"0 0 0.15\"",
            "xyz=\"0 0 0.15abc\"",
            "joint 'tilt': <origin> xyz: '0.15abc' is not a number",
        ),
        (
            "xyz=\"0 0 0.15\"",
            "xyz=\"0 0.15\"",
            "joint 'tilt': <origin> xyz: '0 0.15' is not 3 numbers separated by spaces",
        ),
        (
            "xyz=\"0 0 0.15\"",
            "xyz=\"0 0 1e-400\"",
            "joint 'tilt': <origin> xyz: '1e-400' is too small to represent",
        ),
        ("xyz=\"0 0 0.15\"", "xyz=\"0 ${w} 0.15\"", "is not a number"),
        (
            "effort=\"20\"",
            "effort=\"20 30\"",
            "joint 'tilt': <limit> effort: '20 30' is not one number",
        ),
        (
            "type=\"revolute\"",
            "type=\"hinge\"",
            "joint 'tilt': type 'hinge' is not a URDF joint type",
        ),
    ] {
        let (bad, i) = edit(&text, &tilt, from, to);
        let (l, c) = line_col(&bad, i);
        let msg = message(&bad, "num.urdf");
        assert!(
            msg.starts_with(&format!("num.urdf:{l}:{c}: ")) && msg.contains(expected),
            "{msg}"
        );
    }
    // Structure urdf-rs needs: placed at the element.
    for (from, to, expected) in [
        (
            "<child link=\"tilt_link\"/>",
            "",
            "joint 'tilt': <joint> has no <child>",
        ),
        (
            "<axis xyz=\"0 1 0\"/>",
            "<axis xyz=\"0 1 0\"/><axis xyz=\"1 0 0\"/>",
            "joint 'tilt': <axis> given twice in <joint>",
        ),
        (
            "effort=\"20\" velocity=\"1.5\"",
            "effort=\"20\"",
            "joint 'tilt': <limit> has no 'velocity' attribute",
        ),
        (
            "<parent link=\"pan_link\"/>",
            "<parent/>",
            "joint 'tilt': <parent> has no 'link' attribute",
        ),
    ] {
        let (bad, _) = edit(&text, &tilt, from, to);
        let msg = message(&bad, "s.urdf");
        assert!(
            msg.starts_with("s.urdf:") && msg.contains(expected),
            "{msg}"
        );
    }
    let (bad, _) = edit(
        &text,
        &["<link name=\"pan_link\">", "<collision>"],
        "<cylinder radius=\"0.04\" length=\"0.12\"/>",
        "<cylinder radius=\"0.04\" length=\"0.12\"/><sphere radius=\"1\"/>",
    );
    names(
        &message(&bad, "s.urdf"),
        &["link 'pan_link', collision 1: a second shape in <geometry>"],
    );
}

#[test]
fn urdf_rs_errors_are_plain_and_name_the_joint() {
    // URDF 1.2 makes urdf-rs check limits itself; its message names the joint, and the error is
    // placed at it.
    let text = common::edited(
        &head(),
        &[(
            "<robot name=\"iis_head\">",
            "<robot name=\"iis_head\" version=\"1.2\">",
        )],
    );
    parse(&text, "v12.urdf").unwrap();
    let (bad, _) = edit(
        &text,
        &["<joint name=\"tilt\""],
        "effort=\"20\"",
        "effort=\"-20\"",
    );
    let msg = message(&bad, "v12.urdf");
    let at = position_of(&bad, "v12.urdf", "<joint name=\"tilt\"");
    assert!(msg.starts_with(&format!("{at}: not valid URDF: ")), "{msg}");
    names(&msg, &["tilt", "effort"]);
    assert!(!msg.contains("::") && !msg.contains("Token"), "{msg}");
}

// ---------------------------------------------------------------------------------------------
// 8. Counts

/// A chain of `links` links, the first `movable` joints revolute, the rest fixed.
fn chain(links: usize, movable: usize) -> String {
    let mut s = String::from("<robot name=\"chain\">\n");
    for i in 0..links {
        s += &format!("<link name=\"l{i}\"/>\n");
    }
    for i in 1..links {
        let kind = if i <= movable { "revolute" } else { "fixed" };
        s += &format!(
            "<joint name=\"j{i}\" type=\"{kind}\"><parent link=\"l{}\"/><child link=\"l{i}\"/><origin xyz=\"0 0 0.1\"/><axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>\n",
            i - 1
        );
    }
    s + "</robot>\n"
}

#[test]
fn link_and_movable_joint_counts_are_bounded() {
    use rig::check::{MAX_LINKS, MAX_MOVABLE_JOINTS};
    let robot = parse(&chain(MAX_LINKS, MAX_MOVABLE_JOINTS), "max.urdf").unwrap();
    assert_eq!(
        (robot.links().len(), robot.dof()),
        (MAX_LINKS, MAX_MOVABLE_JOINTS)
    );
    // Counted before urdf-rs reads the file, and placed at the first link or joint too many.
    let text = chain(MAX_LINKS + 1, 3);
    let at = position_of(
        &text,
        "links.urdf",
        &format!("<link name=\"l{MAX_LINKS}\"/>"),
    );
    assert_eq!(
        message(&text, "links.urdf"),
        format!(
            "{at}: the robot has {} links; the rig handles at most {MAX_LINKS}",
            MAX_LINKS + 1
        )
    );
    let text = chain(MAX_MOVABLE_JOINTS + 2, MAX_MOVABLE_JOINTS + 1);
    let excess = format!("<joint name=\"j{}\"", MAX_MOVABLE_JOINTS + 1);
    let at = position_of(&text, "dof.urdf", &excess);
    assert_eq!(
        message(&text, "dof.urdf"),
        format!(
            "{at}: the robot has {} movable joints; the rig handles at most {MAX_MOVABLE_JOINTS}",
            MAX_MOVABLE_JOINTS + 1
        )
    );
    // Robots built in code are held to the same bounds.
    let links: Vec<rig::model::robot::Link> = (0..=MAX_LINKS)
        .map(|i| rig::model::robot::Link {
            name: format!("l{i}"),
            inertial: None,
            visuals: vec![],
            collisions: vec![],
        })
        .collect();
    assert_eq!(
        Robot::new("big", links, vec![], vec![]).unwrap_err(),
        RobotError::TooManyLinks {
            count: MAX_LINKS + 1,
            max: MAX_LINKS
        }
    );
    // A huge file is refused quickly.
    let start = std::time::Instant::now();
    let e = error(&chain(20_000, 10), "huge.urdf");
    assert!(matches!(
        e.robot_error(),
        Some(RobotError::TooManyLinks { count: 20_000, .. })
    ));
    assert!(start.elapsed().as_secs_f64() < 2.0, "{:?}", start.elapsed());
    // A robot of the largest size still stands in a measurement frame (the added link does not
    // count).
    robot
        .in_measurement_frame(&Isometry3::translation(1.0, 0.0, 0.0))
        .unwrap();
}

// ---------------------------------------------------------------------------------------------
// 9. Messages

#[test]
fn causes_are_not_repeated() {
    use std::error::Error;
    let text = head();
    let bad = common::edited(
        &text,
        &[("<child link=\"tilt_link\"/>", "<child link=\"nope\"/>")],
    );
    let e = error(&bad, "u.urdf");
    assert!(e.source().is_none());
    let chain = format!("{:#}", anyhow::Error::from(e));
    assert_eq!(
        chain.matches("refers to unknown link 'nope'").count(),
        1,
        "{chain}"
    );
    let e = rig::model::urdf::load(Path::new("/nonexistent/none.urdf")).unwrap_err();
    assert!(e.source().is_none());
    let chain = format!("{:#}", anyhow::Error::from(e));
    assert_eq!(chain.matches("No such file").count(), 1, "{chain}");
    assert!(
        chain.starts_with("/nonexistent/none.urdf: cannot read: "),
        "{chain}"
    );
}

#[test]
fn numbers_in_messages_are_short() {
    let text = head();
    let (bad, _) = edit(
        &text,
        &["<joint name=\"tilt\""],
        "xyz=\"0 0 0.15\"",
        "xyz=\"0 0 123456789012345678901234567890123456789012345678901234567890\"",
    );
    let msg = message(&bad, "big.urdf");
    // As given: the 17 digits of the nearest double, in exponent form.
    names(&msg, &["z) is 1.2345678901234567e59 m"]);
    assert!(msg.len() < 200, "{msg}");
}

// ---------------------------------------------------------------------------------------------
// 10. Meshes

#[test]
fn meshes_are_counted_not_read() {
    let text = head();
    assert_eq!(parse(&text, "h.urdf").unwrap().mesh_count(), 0);
    let (with_mesh, _) = edit(
        &text,
        &["<link name=\"pan_link\">", "<visual>"],
        "<cylinder radius=\"0.04\" length=\"0.12\"/>",
        "<mesh filename=\"package://missing/pan.stl\" scale=\"0.001 0.001 0.001\"/>",
    );
    let robot = parse(&with_mesh, "mesh.urdf").expect("a missing mesh file is not an error");
    assert_eq!(robot.mesh_count(), 1);
    let link = &robot.link(robot.link_index("pan_link").unwrap());
    assert!(
        matches!(&link.visuals[0].shape, Shape::Mesh { filename, .. } if filename == "package://missing/pan.stl")
    );
}

// ---------------------------------------------------------------------------------------------
// The binary: nothing is written for a bad URDF.

fn synth_refuses(bad: &str, culprit: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("bad.urdf"), bad).unwrap();
    let (ok, _, stderr) = common::run_rig(
        dir.path(),
        &["synth", "--urdf", "bad.urdf", "--out", "x.csv"],
    );
    assert!(!ok, "synth accepted it: {stderr}");
    names(&stderr, &["bad.urdf:"]);
    names(&stderr, culprit);
    assert!(!stderr.contains("panicked"), "{stderr}");
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n != "bad.urdf")
        .collect();
    assert!(left.is_empty(), "synth left {left:?}");
}

#[test]
fn synth_refuses_a_negative_radius_and_writes_nothing() {
    let (bad, _) = edit(
        &head(),
        &["<link name=\"pan_link\">", "<collision>"],
        "radius=\"0.04\"",
        "radius=\"-0.04\"",
    );
    synth_refuses(
        &bad,
        &[
            "link 'pan_link'",
            "collision 1 <cylinder> radius is -0.04 m",
        ],
    );
}

#[test]
fn synth_refuses_a_joint_named_like_a_column_and_writes_nothing() {
    let bad = common::edited(&head(), &[("name=\"tilt\"", "name=\"qw\"")]);
    synth_refuses(&bad, &["joint name 'qw' is a column name"]);
    let bad = common::edited(&head(), &[("<robot", "garbage<robot")]);
    synth_refuses(&bad, &["text before the <robot> element"]);
}

#[test]
fn synth_with_a_missing_urdf_says_so_once() {
    let dir = tempfile::tempdir().unwrap();
    let (ok, _, stderr) = common::run_rig(
        dir.path(),
        &["synth", "--urdf", "none.urdf", "--out", "x.csv"],
    );
    assert!(!ok);
    assert_eq!(stderr.matches("No such file").count(), 1, "{stderr}");
    names(&stderr, &["none.urdf"]);
}

// ---------------------------------------------------------------------------------------------
// Round trips

/// Asserts that two robots are the same to rounding (rotations go through rpy).
#[track_caller]
fn same_robot(a: &Robot, b: &Robot) {
    let close = |x: &Isometry3<f64>, y: &Isometry3<f64>| {
        let d = x.inverse() * y;
        d.translation.vector.norm() <= 1e-12 * (1.0 + x.translation.vector.norm())
            && d.rotation.angle() < 1e-12
    };
    assert_eq!(a.name(), b.name());
    assert_eq!(a.links().len(), b.links().len());
    for (x, y) in a.links().iter().zip(b.links()) {
        assert_eq!(x.name, y.name);
        match (&x.inertial, &y.inertial) {
            (Some(i), Some(j)) => {
                assert_eq!((i.mass, i.inertia), (j.mass, j.inertia), "link {}", x.name);
                assert!(close(&i.link_from_inertial, &j.link_from_inertial));
            }
            (None, None) => {}
            _ => panic!("link {}: inertial lost or gained", x.name),
        }
        for (g, h) in x
            .visuals
            .iter()
            .chain(&x.collisions)
            .zip(y.visuals.iter().chain(&y.collisions))
        {
            assert_eq!(
                (&g.name, &g.shape, &g.material),
                (&h.name, &h.shape, &h.material)
            );
            assert!(
                close(&g.link_from_shape, &h.link_from_shape),
                "link {}",
                x.name
            );
        }
    }
    for (x, y) in a.joints().iter().zip(b.joints()) {
        assert_eq!(
            (&x.name, x.kind.limits(), &x.parent, &x.child, x.dynamics),
            (&y.name, y.kind.limits(), &y.parent, &y.child, y.dynamics)
        );
        assert_eq!(
            (x.kind.as_str(), effort_velocity(x.kind)),
            (y.kind.as_str(), effort_velocity(y.kind)),
            "joint {}",
            x.name
        );
        match (x.kind.axis(), y.kind.axis()) {
            (Some(p), Some(q)) => assert!((p.into_inner() - q.into_inner()).norm() < 1e-15),
            (None, None) => {}
            _ => panic!("joint {}: axis lost or gained", x.name),
        }
        assert!(
            close(&x.parent_from_joint, &y.parent_from_joint),
            "joint {}",
            x.name
        );
    }
    assert_eq!(a.materials(), b.materials());
}

/// The `<limit>` effort and velocity of a movable joint.
fn effort_velocity(kind: JointKind) -> Option<(f64, f64)> {
    match kind {
        JointKind::Continuous {
            effort, velocity, ..
        } => Some((effort, velocity)),
        _ => kind.limits().map(|l| (l.effort, l.velocity)),
    }
}

#[test]
fn shipped_robots_round_trip() {
    for name in SHIPPED {
        let robot = common::robot(name);
        let text = rig::model::urdf::to_string(&robot).unwrap();
        let back = parse(&text, "written.urdf").unwrap();
        same_robot(&robot, &back);
        // And once more: the written text is a fixed point.
        assert_eq!(rig::model::urdf::to_string(&back).unwrap(), text, "{name}");
    }
}

/// Every number of a shipped URDF set to an extreme that is still accepted.
fn extreme(text: &str, rng: &mut ChaCha8Rng) -> String {
    use rig::check::{MAX_LENGTH_M, MAX_PRISMATIC_LIMIT_M, MAX_REVOLUTE_LIMIT_RAD};
    let mut out = text.to_string();
    let mut pick = |choices: &[&str]| choices[rng.random_range(0..choices.len())].to_string();
    let length = MAX_LENGTH_M.to_string();
    // Origins: the extremes of the range, tiny and negative zero.
    let origins: Vec<(usize, usize)> = out
        .match_indices("xyz=\"")
        .map(|(i, _)| (i + 5, i + 5 + out[i + 5..].find('"').unwrap()))
        .collect();
    for &(s, e) in origins.iter().rev() {
        let before = &out[..s];
        let axis_like = before.ends_with("<axis xyz=\"");
        let in_joint = before
            .rfind("<joint")
            .is_some_and(|j| before.rfind("</joint>").is_none_or(|e| e < j));
        let v = if axis_like {
            pick(&["0 0 1", "1e-3 0 0", "-0 1e300 0", "3 4 0"])
        } else if in_joint {
            // Joint origins add up along a chain (at most 8 joints deep here, two prismatic
            // joints of ±100 m): 8 × 700·√3 + 200 < 10 000 m.
            format!(
                "{} {} {}",
                pick(&["700", "-700", "1e-300", "-0"]),
                pick(&["700", "-1e-300", "0"]),
                pick(&["-700", "1e-12", "-0"])
            )
        } else {
            format!(
                "{} {} {}",
                pick(&[&length, &format!("-{length}"), "1e-300", "-0", "0.1"]),
                pick(&[&length, "-1e-300", "0", "2.5"]),
                pick(&[&format!("-{length}"), "1e-12", "-0"])
            )
        };
        out.replace_range(s..e, &v);
    }
    let rpys: Vec<(usize, usize)> = out
        .match_indices("rpy=\"")
        .map(|(i, _)| (i + 5, i + 5 + out[i + 5..].find('"').unwrap()))
        .collect();
    for &(s, e) in rpys.iter().rev() {
        let v = format!(
            "{} {} {}",
            pick(&["3.141592653589793", "-0", "1e-300", "1e6"]),
            pick(&["1.5707963267948966", "-1.5707963267948966", "0"]),
            pick(&["-3.141592653589793", "100", "0"])
        );
        out.replace_range(s..e, &v);
    }
    // Limits, effort, velocity, damping, friction, masses.
    let revolute = MAX_REVOLUTE_LIMIT_RAD.to_string();
    let prismatic = MAX_PRISMATIC_LIMIT_M.to_string();
    let mut result = String::new();
    let mut kind = "";
    for line in out.lines() {
        let mut line = line.to_string();
        if line.contains("type=\"prismatic\"") {
            kind = "prismatic";
        } else if line.contains("<joint") {
            kind = "revolute";
        }
        if line.contains("<limit") {
            let max = if kind == "prismatic" {
                &prismatic
            } else {
                &revolute
            };
            line = format!(
                "    <limit lower=\"-{max}\" upper=\"{}\" effort=\"{}\" velocity=\"{}\"/>",
                pick(&[max, "1e-9"]),
                pick(&["1e9", "0", "1e-300"]),
                pick(&["1e9", "0", "1e-9"])
            );
        }
        if line.contains("<dynamics") {
            line = format!(
                "    <dynamics damping=\"{}\" friction=\"{}\"/>",
                pick(&["1e9", "0", "1e-300"]),
                pick(&["1e9", "-0", "1e-300"])
            );
        }
        if line.contains("<mass") {
            line = format!(
                "      <mass value=\"{}\"/>",
                pick(&["1e6", "1e-300", "0", "2"])
            );
        }
        if line.contains("<inertia ") {
            line = pick(&[
                "      <inertia ixx=\"1e6\" ixy=\"0\" ixz=\"0\" iyy=\"1e6\" iyz=\"0\" izz=\"1e6\"/>",
                "      <inertia ixx=\"0\" ixy=\"0\" ixz=\"0\" iyy=\"0\" iyz=\"0\" izz=\"0\"/>",
                "      <inertia ixx=\"1e-300\" ixy=\"-0\" ixz=\"0\" iyy=\"1e-300\" iyz=\"0\" izz=\"1e-300\"/>",
                "      <inertia ixx=\"2\" ixy=\"1\" ixz=\"1\" iyy=\"2\" iyz=\"1\" izz=\"2\"/>",
            ]);
        }
        result += &line;
        result.push('\n');
    }
    // Shape sizes at both ends of their range.
    for attr in ["radius=\"", "length=\"", "size=\""] {
        let spans: Vec<(usize, usize)> = result
            .match_indices(attr)
            .map(|(i, _)| {
                (
                    i + attr.len(),
                    i + attr.len() + result[i + attr.len()..].find('"').unwrap(),
                )
            })
            .collect();
        for &(s, e) in spans.iter().rev() {
            let v = if attr == "size=\"" {
                format!("{length} 1e-300 0.5")
            } else {
                pick(&[&length, "1e-300", "0.25"])
            };
            result.replace_range(s..e, &v);
        }
    }
    result
}

#[test]
fn extreme_but_accepted_robots_round_trip() {
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    let mut accepted = 0;
    for round in 0..30 {
        for name in SHIPPED {
            let text = extreme(&shipped_text(name), &mut rng);
            let robot = parse(&text, "extreme.urdf")
                .unwrap_or_else(|e| panic!("round {round}, {name}: {e}\n{text}"));
            let written = rig::model::urdf::to_string(&robot).unwrap();
            let back = parse(&written, "written.urdf")
                .unwrap_or_else(|e| panic!("round {round}, {name}: {e}\n{written}"));
            same_robot(&robot, &back);
            accepted += 1;
        }
    }
    assert_eq!(accepted, 90);
}

#[test]
fn robots_built_in_code_are_checked_by_robot_new() {
    let robot = common::robot("iis_head");
    let mut links = robot.links().to_vec();
    let pan = robot.link_index("pan_link").unwrap();
    links[pan].collisions[0].shape = Shape::Cylinder {
        radius: -0.04,
        length: 0.1,
    };
    let e = Robot::new("h", links, robot.joints().to_vec(), vec![]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "link 'pan_link': collision 1 <cylinder> radius is -0.04 m; it must be finite, > 0 and at most 10000 m"
    );
    let mut joints = robot.joints().to_vec();
    let tilt = robot.joint_index("tilt").unwrap();
    let JointKind::Revolute { limits, .. } = &mut joints[tilt].kind else {
        panic!("tilt is revolute");
    };
    limits.velocity = f64::NAN;
    let e = Robot::new("h", robot.links().to_vec(), joints, vec![]).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("joint 'tilt': <limit> velocity is NaN rad/s"),
        "{e}"
    );
    let mut joints = robot.joints().to_vec();
    joints[tilt].parent_from_joint.translation.vector = Vector3::new(0.0, f64::INFINITY, 0.0);
    let e = Robot::new("h", robot.links().to_vec(), joints, vec![]).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("joint 'tilt': <origin> xyz (y) is inf m"),
        "{e}"
    );
}

// ---------------------------------------------------------------------------------------------
// A seeded mutator over the shipped URDFs: every case ends in a clean error or in a robot whose
// URDF reads back.

fn mutate(text: &str, rng: &mut ChaCha8Rng) -> String {
    const NUMBERS: [&str; 12] = [
        "NaN",
        "inf",
        "-inf",
        "1e308",
        "-1e308",
        "-0",
        "1e-400",
        "1e-300",
        "-1",
        "0",
        "18446744073709551615",
        "1e5",
    ];
    let mut s = text.to_string();
    for _ in 0..rng.random_range(1..4) {
        match rng.random_range(0..6) {
            0 if !s.is_empty() => {
                // A byte flip at a character boundary, to an ASCII character.
                let mut i = rng.random_range(0..s.len());
                while !s.is_char_boundary(i) {
                    i -= 1;
                }
                let c = s[i..].chars().next().unwrap();
                let new = (rng.random_range(32u8..127)) as char;
                s.replace_range(i..i + c.len_utf8(), &new.to_string());
            }
            1 | 2 => {
                // A number swapped for an extreme.
                let spans: Vec<(usize, usize)> = s
                    .char_indices()
                    .filter(|(i, c)| {
                        (c.is_ascii_digit() || *c == '-')
                            && (*i == 0 || !s.as_bytes()[i - 1].is_ascii_alphanumeric())
                    })
                    .map(|(i, _)| {
                        let e = i + s[i..]
                            .find(|c: char| !(c.is_ascii_digit() || "-.eE+".contains(c)))
                            .unwrap_or(s.len() - i);
                        (i, e)
                    })
                    .collect();
                if !spans.is_empty() {
                    let (a, b) = spans[rng.random_range(0..spans.len())];
                    s.replace_range(a..b, NUMBERS[rng.random_range(0..NUMBERS.len())]);
                }
            }
            3 | 4 => {
                // A line dropped or duplicated.
                let mut lines: Vec<&str> = s.lines().collect();
                if !lines.is_empty() {
                    let i = rng.random_range(0..lines.len());
                    if rng.random_bool(0.5) {
                        lines.remove(i);
                    } else {
                        lines.insert(i, lines[i]);
                    }
                }
                s = lines.join("\n");
            }
            _ => {
                // A name swapped for a reserved or awkward one.
                const NAMES: [&str; 6] = ["x", "", "measurement_frame", "a,b", " pad", "test"];
                if let Some(i) = s
                    .match_indices("name=\"")
                    .map(|(i, _)| i)
                    .nth(rng.random_range(0..20))
                {
                    let s0 = i + 6;
                    let e = s0 + s[s0..].find('"').unwrap_or(0);
                    s.replace_range(s0..e, NAMES[rng.random_range(0..NAMES.len())]);
                }
            }
        }
    }
    s
}

#[test]
fn mutated_urdfs_end_cleanly() {
    let cases: usize = std::env::var("RIG_FUZZ_URDF_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1500);
    let mut rng = ChaCha8Rng::seed_from_u64(20251010);
    let texts: Vec<String> = SHIPPED.iter().map(|n| shipped_text(n)).collect();
    let (mut accepted, mut refused) = (0, 0);
    let start = std::time::Instant::now();
    for case in 0..cases {
        let text = mutate(&texts[case % texts.len()], &mut rng);
        let outcome = std::panic::catch_unwind(|| parse(&text, "fuzz.urdf"));
        let result = outcome.unwrap_or_else(|_| panic!("case {case} panicked:\n{text}"));
        match result {
            Ok(robot) => {
                accepted += 1;
                let written = rig::model::urdf::to_string(&robot)
                    .unwrap_or_else(|e| panic!("case {case}: {e}\n{text}"));
                let back = parse(&written, "written.urdf")
                    .unwrap_or_else(|e| panic!("case {case}: {e}\n{written}"));
                same_robot(&robot, &back);
            }
            Err(e) => {
                refused += 1;
                let msg = e.to_string();
                println!("MSG {}", msg.split_once(": ").map_or(msg.as_str(), |x| x.1));
                if msg.contains("not valid URDF") {
                    println!("TEXT {case}\n{text}\nENDTEXT");
                }
                assert!(msg.starts_with("fuzz.urdf"), "case {case}: {msg}");
                for internal in ["XmlEvent", "Token", "token", "::"] {
                    assert!(!msg.contains(internal), "case {case}: {msg}\n{text}");
                }
                assert!(msg.len() < 600, "case {case}: {msg}");
            }
        }
    }
    eprintln!(
        "mutated URDFs: {cases} cases, {accepted} accepted and re-read, {refused} refused, {:.2} s",
        start.elapsed().as_secs_f64()
    );
    assert!(accepted > 0 && refused > 0);
}

// ---------------------------------------------------------------------------------------------
// Joint kinds: a fixed joint has no axis

#[test]
fn a_fixed_joints_axis_is_read_and_dropped() {
    let text = shipped_text("iis_head");
    let anchor = "<joint name=\"plate_left_mount\" type=\"fixed\">";
    let original = parse(&text, "head.urdf").unwrap();
    for axis in ["0 0 1", "0 0 0", "1e300 0 0"] {
        let with_axis = text.replacen(anchor, &format!("{anchor}<axis xyz=\"{axis}\"/>"), 1);
        assert_ne!(with_axis, text, "anchor found");
        let robot = parse(&with_axis, "f.urdf").unwrap();
        let j = &robot.joint(robot.joint_index("plate_left_mount").unwrap());
        assert_eq!(j.kind, JointKind::Fixed, "axis {axis}");
        assert_eq!(j.kind.axis(), None);
        // Nothing else depends on it: the robot is the one without the axis.
        assert_eq!(robot, original, "axis {axis}");
        // Written with URDF's default axis, which reads back to the same robot.
        let written = rig::model::urdf::to_string(&robot).unwrap();
        let at = written.find("<joint name=\"plate_left_mount\"").unwrap();
        let element = &written[at..at + written[at..].find("</joint>").unwrap()];
        assert!(element.contains("<axis xyz=\"1 0 0\"/>"), "{element}");
        let kinds = |r: &Robot| r.joints().iter().map(|j| j.kind).collect::<Vec<_>>();
        assert_eq!(kinds(&parse(&written, "w.urdf").unwrap()), kinds(&robot));
    }
    // A movable joint keeps its (normalised) axis, which Robot::movable_axis gives.
    let m = original.movable_index_by_name("tilt").unwrap();
    let axis = original.movable_axis(m);
    assert_eq!(original.movable(m).kind.axis(), Some(axis));
    assert!((axis.norm() - 1.0).abs() < 1e-15);
}
