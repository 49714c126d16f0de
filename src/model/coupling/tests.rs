use super::*;

fn arm() -> Robot {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/arm6.urdf");
    crate::model::urdf::load(&path).unwrap()
}

fn message(texts: &[&str]) -> String {
    Couplings::parse(texts, &arm()).unwrap_err().to_string()
}

#[test]
fn a_fanuc_elbow_is_read_and_inverted() {
    let robot = arm();
    let c = Couplings::parse(&["elbow=elbow+shoulder_lift"], &robot).unwrap();
    let file_q = [0.1, -0.4, 0.3, 0.2, -0.5, 0.7];
    let urdf_q = c.urdf_from_file(&file_q);
    assert_eq!(urdf_q[2], 0.3 + -0.4);
    assert_eq!(&urdf_q[..2], &file_q[..2]);
    assert_eq!(&urdf_q[3..], &file_q[3..]);
    let back = c.file_from_urdf(&urdf_q);
    for (a, b) in back.iter().zip(file_q) {
        assert!((a - b).abs() < 1e-15, "{a} vs {b}");
    }
    assert_eq!(c.texts(), ["elbow = elbow + shoulder_lift"]);
}

#[test]
fn coefficients_signs_and_spaces_parse_and_print_back() {
    let robot = arm();
    let texts = [
        "wrist_3 = wrist_3 - 0.0123*wrist_2",
        "wrist_1=-wrist_1+2*elbow - shoulder_lift*0.5",
    ];
    let c = Couplings::parse(&texts, &robot).unwrap();
    let q = [0.0, 0.2, 0.3, 0.4, 0.5, 0.6];
    let u = c.urdf_from_file(&q);
    assert!((u[3] - (-0.4 + 0.6 - 0.1)).abs() < 1e-15);
    assert!((u[5] - (0.6 - 0.0123 * 0.5)).abs() < 1e-15);
    let printed = c.texts();
    assert_eq!(
        printed,
        [
            "wrist_1 = -wrist_1 + 2*elbow - 0.5*shoulder_lift",
            "wrist_3 = wrist_3 - 0.0123*wrist_2"
        ]
    );
    assert_eq!(Couplings::parse(&printed, &robot).unwrap(), c);
}

#[test]
fn every_mistake_is_named() {
    assert!(message(&["elbo=elbow"]).contains("'elbo' is not a movable joint"));
    assert!(message(&["elbow"]).contains("expected NAME=EXPR"));
    assert!(message(&["elbow=elbow+"]).contains("expected a number or a movable joint"));
    assert!(message(&["elbow=elbow+0.1"]).contains("no constant term"));
    assert!(message(&["elbow=elbow elbow"]).contains("expected '+' or '-'"));
    assert!(message(&["elbow=elbow+elbow"]).contains("appears twice"));
    assert!(message(&["elbow=elbow-wrist_1", "elbow=elbow+wrist_1"]).contains("coupled twice"));
    assert!(message(&["elbow=0*wrist_1+elbow"]).contains("outside ±[1e-6, 1000]"));
    assert!(message(&["elbow=1e-300*wrist_1+elbow"]).contains("outside ±[1e-6, 1000]"));
    assert!(message(&["elbow=1e9*wrist_1+elbow"]).contains("outside ±[1e-6, 1000]"));
    assert!(message(&["elbow=1e999*wrist_1+elbow"]).contains("coefficient '1e999'"));
    assert!(message(&["elbow=elbow"]).contains("given as itself"));
    assert!(message(&["elbow=1*elbow"]).contains("given as itself"));
    let long = format!("elbow=elbow+{}wrist_1", " ".repeat(100_000));
    assert!(message(&[long.as_str()]).len() < 400);
    // Two joints given by the same file value: nothing recovers the file's values.
    let singular = message(&["elbow=shoulder_lift"]);
    assert!(singular.contains("not invertible"), "{singular}");
}

#[test]
fn no_coupling_is_the_identity() {
    let c = Couplings::default();
    assert!(c.is_empty());
    assert_eq!(c.urdf_from_file(&[1.0, 2.0]), vec![1.0, 2.0]);
    assert_eq!(c.to_string(), "none");
}
