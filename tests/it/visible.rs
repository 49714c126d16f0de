//! Plans the instrument can see (issue 25, deliverable 3): a poses plan draws only
//! configurations in which every target is measurable on the nominal robot, and
//! `range = "visible"` sweeps each joint over the widest range about home that stays
//! measurable; both against the same plans drawn without looking.

use rig::experiment::plan::{self, Observer};
use rig::experiment::scenario::{Measurement, Scenario, ScenarioError};
use rig::experiment::visible::Sight;

use crate::common;

/// `scenarios/NAME.toml` with `edits` applied, parsed as if shipped.
fn shipped_text(name: &str, edits: &[(&str, &str)]) -> (String, String) {
    let path = format!("scenarios/{name}.toml");
    let text = std::fs::read_to_string(common::crate_path(&path)).unwrap();
    (common::edited(&text, edits), path)
}

fn parse(name: &str, edits: &[(&str, &str)]) -> Result<Scenario, ScenarioError> {
    let (text, path) = shipped_text(name, edits);
    rig::experiment::scenario::parse(&text, &common::crate_path(&path))
        .map(|mut s| s.points.remove(0))
}

/// The arm with the tracker, as shipped but planned from random poses (the shipped per-joint
/// ranges left out: the whole central half of every joint's travel), refined and compensated.
const ARM_POSES: &[(&str, &str)] = &[
    (
        "methods = [\"point\", \"refined\", \"compensated\"]",
        "methods = [\"refined\", \"compensated\"]",
    ),
    (
        "range_fraction = 0.5\n",
        "range_fraction = 0.5\nkind = \"poses\"\n",
    ),
    ("[plan.joints.shoulder_pan]\nrange_deg = 15\n", ""),
    ("[plan.joints.wrist_2]\nrange_deg = 15\n", ""),
];

/// The share of the views of `s`'s plan measured on the nominal robot (exactly, by its
/// instrument without the planning margins), with its configurations as drawn (`looking`) or
/// as the same plan draws them without looking.
fn nominal_share(s: &Scenario, looking: bool) -> f64 {
    let Measurement::Instrument(instrument) = &s.measurement else {
        panic!("an instrument")
    };
    let mut p = s.plan.clone();
    if !looking {
        p.drawn = None;
    }
    let cmds = plan::commands(&s.robot, &p, s.seed);
    let poses = cmds.iter().map(|c| {
        (s.robot.root_from_links(&c.q).into_iter())
            .map(|l| s.world_from_root * l)
            .collect::<Vec<_>>()
    });
    let m = plan::measure(
        &s.robot,
        &s.ends,
        &cmds,
        poses,
        Observer::Expected { instrument },
    );
    m.views_measured() as f64 / m.views_commanded() as f64
}

#[test]
fn a_poses_plan_on_the_arm_sees_what_it_draws_and_loses_at_most_5_percent_of_its_views() {
    let edits = [ARM_POSES, &[("trials = 20", "trials = 4")]].concat();
    let (text, path) = shipped_text("arm6_tracker", &edits);
    let set = common::scenario(&text, &path);
    let s = &set.points[0];
    let drawn = s
        .plan
        .drawn
        .as_ref()
        .expect("a poses plan with a tracker is drawn visible");
    assert_eq!(drawn.poses.len(), 120);
    assert_eq!(drawn.tests.len(), 19);
    assert_eq!(drawn.acceptance.accepted, 139);
    assert!(drawn.acceptance.drawn > 139, "{:?}", drawn.acceptance);
    // Every drawn configuration is measurable under the planning margins.
    let Measurement::Instrument(instrument) = &s.measurement else {
        panic!()
    };
    let sight = Sight::new(&s.robot, &s.ends, instrument, s.world_from_root);
    for q in drawn.poses.iter().chain(&drawn.tests) {
        assert_eq!(sight.loss(q), None, "{q:?}");
    }
    // Drawn without looking, the same plan loses views on the nominal robot itself.
    let blind = nominal_share(s, false);
    assert_eq!(nominal_share(s, true), 1.0);
    assert!(blind < 0.9, "blind share {blind}");
    // The true robot, with its error and its servo sag, loses at most 5 %.
    let (_, summary) = common::run_and_summarise(&set, 2);
    let p = &summary.points[0];
    let share = p.views_measured as f64 / p.views_commanded as f64;
    println!(
        "arm poses plan: {} of {} drawn kept; blind {:.1} % on the nominal; true {:.1} % ({} of {})",
        drawn_kept(p),
        p.visible_plan.as_ref().unwrap().drawn,
        100.0 * blind,
        100.0 * share,
        p.views_measured,
        p.views_commanded
    );
    assert!(share >= 0.95, "{share}: {:?}", p.lost_views);
    for m in &p.methods {
        assert_eq!(m.trials_ok, p.trials, "{}: {:?}", m.method, m.failures);
    }
}

fn drawn_kept(p: &rig::report::PointSummary) -> usize {
    p.visible_plan.as_ref().map_or(0, |v| v.accepted)
}

/// Runs `name` with `edits` (3 trials) and returns its summary's first point.
fn run_point(name: &str, edits: &[(&str, &str)]) -> rig::report::PointSummary {
    let (text, path) = shipped_text(name, edits);
    let set = common::scenario(&text, &path);
    let (_, summary) = common::run_and_summarise(&set, 2);
    summary.points.into_iter().next().unwrap()
}

#[test]
fn range_visible_keeps_every_groups_views_on_the_head_and_the_arm() {
    // The head, as the main job but every joint swept over its visible range.
    let head = &[
        ("trials = 50", "trials = 3"),
        ("[plan.joints.pan]\nrange_deg = 45\n", ""),
        (
            "test_configurations = 19\n",
            "test_configurations = 19\nrange = \"visible\"\n",
        ),
    ];
    // The arm, as shipped but over the whole central 80 % of every joint without looking, or
    // over its visible range.
    let arm_blind: &[(&str, &str)] = &[
        ("trials = 20", "trials = 3"),
        ("range_fraction = 0.5\n", "range_fraction = 0.8\n"),
        ("[plan.joints.shoulder_pan]\nrange_deg = 15\n", ""),
        ("[plan.joints.wrist_2]\nrange_deg = 15\n", ""),
    ];
    let arm = &[
        arm_blind,
        &[(
            "range_fraction = 0.8\n",
            "range_fraction = 0.8\nrange = \"visible\"\n",
        )],
    ]
    .concat();
    let blind = run_point("arm6_tracker", arm_blind);
    assert!(
        blind.lost_views.iter().any(|l| l.group != "test"),
        "without looking the arm's groups lose views: {:?}",
        blind.lost_views
    );
    for (name, edits) in [("noisy", &head[..]), ("arm6_tracker", &arm[..])] {
        let p = run_point(name, edits);
        let v = p.visible_plan.as_ref().expect("a visible plan");
        println!(
            "{name}: {:?}; {} of {} views",
            v, p.views_measured, p.views_commanded
        );
        assert!(p.lost_views.is_empty(), "{name}: {:?}", p.lost_views);
        assert_eq!(p.views_measured, p.views_commanded);
        assert!(!v.ranges.is_empty());
        for r in &v.ranges {
            let [lo, hi] = r.range_deg.or(r.range_mm).unwrap();
            assert!(lo < hi, "{name} {}: [{lo}, {hi}]", r.joint);
        }
        for m in &p.methods {
            assert_eq!(
                m.trials_ok, p.trials,
                "{name} {}: {:?}",
                m.method, m.failures
            );
        }
    }
}

#[test]
fn a_visible_range_lies_within_the_swept_range_about_home_and_is_deterministic() {
    let edits = &[
        (
            "range_fraction = 0.5\n",
            "range_fraction = 0.5\nrange = \"visible\"\n",
        ),
        ("[plan.joints.shoulder_pan]\nrange_deg = 15\n", ""),
        ("[plan.joints.wrist_2]\nrange_deg = 15\n", ""),
    ];
    let a = parse("arm6_tracker", edits).unwrap();
    let b = parse("arm6_tracker", edits).unwrap();
    assert_eq!(a.plan, b.plan);
    let c = parse(
        "arm6_tracker",
        &[edits, &[("seed = 1", "seed = 2")][..]].concat(),
    )
    .unwrap();
    assert_ne!(
        a.plan.drawn, c.plan.drawn,
        "another seed draws other test configurations"
    );
    assert_eq!(
        a.plan.ranges, c.plan.ranges,
        "the visible ranges do not depend on the seed"
    );
    for m in 0..a.robot.dof() {
        let swept = plan::swept_range(&a.robot, m, 0.5);
        let r = a.plan.ranges[m];
        assert!(
            r.lower >= swept.lower - 1e-12 && r.upper <= swept.upper + 1e-12,
            "{m}: {r:?}"
        );
        assert!(r.contains(a.plan.home[m]), "{m}: {r:?}");
        assert_eq!(a.plan.test_ranges[m], r);
    }
    assert_eq!(a.plan.visible, (0..a.robot.dof()).collect::<Vec<_>>());
}

/// The error text of `name` with `edits`.
fn refusal(name: &str, edits: &[(&str, &str)]) -> String {
    parse(name, edits).expect_err("refused").to_string()
}

#[test]
fn plans_that_cannot_be_seen_are_refused_naming_the_commonest_cause() {
    // Reflectors that accept ±6° (1° inside the planning margin): random poses hardly ever
    // face the station.
    let narrow = (
        "distance_mm = 3000.0",
        "distance_mm = 3000.0\nacceptance_deg = 6.0",
    );
    let e = refusal("arm6_tracker", &[ARM_POSES, &[narrow]].concat());
    assert!(
        e.contains("plan.kind") && e.contains("keep every target measurable"),
        "{e}"
    );
    assert!(
        e.contains("the commonest cause: target 'smr' too oblique in"),
        "{e}"
    );
    // The robot turned 45° away from the station: at home the reflector is too oblique.
    let away = (
        "\n[plan]\n",
        "\n[placement]\nbase_xyz_mm = [0.0, 0.0, 3000.0]\nbase_rpy_deg = [45.0, 0.0, 0.0]\n\n[plan]\n",
    );
    let e = refusal(
        "arm6_tracker",
        &[
            narrow,
            away,
            (
                "range_fraction = 0.5\n",
                "range_fraction = 0.5\nrange = \"visible\"\n",
            ),
            ("[plan.joints.shoulder_pan]\nrange_deg = 15\n", ""),
            ("[plan.joints.wrist_2]\nrange_deg = 15\n", ""),
        ],
    );
    assert!(
        e.contains("plan.range") && e.contains("at home, target 'smr'"),
        "{e}"
    );
}

#[test]
fn range_visible_is_refused_where_it_cannot_mean_anything() {
    let plan = (
        "range_fraction = 0.5\n",
        "range_fraction = 0.5\nrange = \"wide\"\n",
    );
    let e = refusal("arm6_tracker", &[plan]);
    assert!(
        e.contains("plan.range") && e.contains("must be \"visible\" (got \"wide\")"),
        "{e}"
    );
    let both = (
        "[plan.joints.wrist_2]\nrange_deg = 15\n",
        "[plan.joints.wrist_2]\nrange_deg = 15\nrange = \"visible\"\n",
    );
    let e = refusal("arm6_tracker", &[both]);
    assert!(
        e.contains("plan.joints.wrist_2.range_deg") && e.contains("not both"),
        "{e}"
    );
    let poses = [
        ARM_POSES,
        &[(
            "kind = \"poses\"\n",
            "kind = \"poses\"\nrange = \"visible\"\n",
        )],
    ]
    .concat();
    let e = refusal("arm6_tracker", &poses);
    assert!(
        e.contains("plan.range") && e.contains("is for joint plans"),
        "{e}"
    );
    let earlier = (
        "range_fraction = 0.5\n",
        "range_fraction = 0.5\nrange = \"visible\"\nmove_earlier_joints = true\n",
    );
    let e = refusal(
        "arm6_tracker",
        &[
            earlier,
            ("[plan.joints.shoulder_pan]\nrange_deg = 15\n", ""),
            ("[plan.joints.wrist_2]\nrange_deg = 15\n", ""),
        ],
    );
    assert!(e.contains("move_earlier_joints"), "{e}");
}

#[test]
fn one_links_forward_kinematics_is_that_of_every_link() {
    let arm = common::robot("arm6");
    let mut rng = rig::truth::random::rng(7, 1);
    for _ in 0..20 {
        let q: Vec<f64> = (0..arm.dof())
            .map(|m| {
                let r = arm.movable(m).range();
                rig::truth::random::uniform(&mut rng, r.lower, r.upper)
            })
            .collect();
        let all = arm.root_from_links(&q);
        for l in arm.link_indices() {
            let one = arm.root_from_link(&q, l);
            let d = (one.inverse() * all[l]).to_homogeneous() - nalgebra::Matrix4::identity();
            assert!(d.abs().max() < 1e-14, "{}: {d}", arm.link(l).name);
        }
    }
}
