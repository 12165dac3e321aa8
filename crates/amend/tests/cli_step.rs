//! `amend step` as a user scripts it: one step, then the next from the printed history and
//! plan, equal to two steps of one learner in the library; and every bad input refused.

use std::io::Write;
use std::process::{Command as Process, Stdio};
use std::sync::Arc;

use amend_core::{Correction, Interpretation, LearnerSpec, Norm, Trajectory};
use amend_learn::{SceneTask, Task, step, step_interpreted};
use amend_plan::TaskSettings;
use amend_robot::{Robot, Scene};
use serde_json::{Value, json};

/// Runs `amend step ARGS` with `request` on stdin: (success, stdout, stderr).
fn amend_step(args: &[&str], request: &Value) -> (bool, String, String) {
    let mut child = Process::new(env!("CARGO_BIN_EXE_amend"))
        .arg("step")
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(request.to_string().as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    (
        out.status.success(),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

const ARGS: [&str; 10] = [
    "--scene",
    "study-wide",
    "--norm",
    "velocity",
    "--learner",
    "kalman",
    "--beta",
    "10",
    "--waypoints",
    "11",
];

fn correction_at(plan: &Trajectory, t: usize, joint: usize, by: f64) -> Correction {
    let mut q = plan.waypoint(t).to_vec();
    q[joint] += by;
    Correction::new(t, q)
}

/// The task `amend step --scene study-wide --waypoints 11` builds.
fn study_wide_task() -> SceneTask {
    let robot = Arc::new(Robot::jaco2());
    let scene = Scene::builtin("study-wide", &robot).unwrap();
    SceneTask::from_preferences(robot, scene, TaskSettings::default(), 11, 6)
        .unwrap()
        .task
}

#[test]
fn two_steps_from_the_command_line_equal_two_steps_of_one_learner() {
    let task = study_wide_task();
    let k = task.feature_names().len();
    let mut learner = LearnerSpec::kalman().build(k, 10.0, &vec![0.0; k]).unwrap();
    let first_plan = task.plan(&vec![0.0; k], None).trajectory;
    let c1 = correction_at(&first_plan, 5, 1, 0.2);
    let s1 = step(
        &task,
        &first_plan,
        std::slice::from_ref(&c1),
        &Norm::velocity(),
        learner.as_mut(),
    )
    .unwrap();
    let c2 = correction_at(&s1.plan.trajectory, 3, 2, -0.15);
    let s2 = step(
        &task,
        &s1.plan.trajectory,
        std::slice::from_ref(&c2),
        &Norm::velocity(),
        learner.as_mut(),
    )
    .unwrap();

    let (ok, out, err) = amend_step(&ARGS, &json!({ "corrections": [c1] }));
    assert!(ok, "{err}");
    let one: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(one["features"], json!(["laptop", "over_table", "table"]));
    assert_eq!(one["learner"], "kalman");
    assert_eq!(one["plan"]["status"]["status"], "converged");
    assert_eq!(one["covariance"].as_array().unwrap().len(), 3);
    assert_eq!(one["history"].as_array().unwrap().len(), 1);
    let weights: Vec<f64> = serde_json::from_value(one["weights"].clone()).unwrap();
    assert_eq!(weights, s1.weights);

    let request = json!({
        "corrections": [c2],
        "plan": one["plan"]["trajectory"],
        "history": one["history"],
    });
    let (ok, out, err) = amend_step(&ARGS, &request);
    assert!(ok, "{err}");
    let two: Value = serde_json::from_str(&out).unwrap();
    let weights: Vec<f64> = serde_json::from_value(two["weights"].clone()).unwrap();
    assert_eq!(weights, s2.weights, "the history carries the belief");
    assert_eq!(two["history"].as_array().unwrap().len(), 2);
    let plan: Trajectory = serde_json::from_value(two["plan"]["trajectory"].clone()).unwrap();
    assert_eq!(plan, s2.plan.trajectory);
}

/// Under `adaptive`, the printed `corrected` list carries the belief from one call to the
/// next: two calls equal two steps of one interpreter and one learner.
#[test]
fn two_adaptive_steps_from_the_command_line_equal_two_steps_of_one_belief() {
    let task = study_wide_task();
    let k = task.feature_names().len();
    let mut learner = LearnerSpec::Gradient.build(k, 10.0, &vec![0.0; k]).unwrap();
    let mut interpreter = Interpretation::adaptive().start(&[]).unwrap();
    let first_plan = task.plan(&vec![0.0; k], None).trajectory;
    let c1 = correction_at(&first_plan, 5, 1, 0.2);
    let s1 = step_interpreted(
        &task,
        &first_plan,
        std::slice::from_ref(&c1),
        &mut interpreter,
        learner.as_mut(),
    )
    .unwrap();
    let c2 = correction_at(&s1.plan.trajectory, 3, 2, -0.15);
    let s2 = step_interpreted(
        &task,
        &s1.plan.trajectory,
        std::slice::from_ref(&c2),
        &mut interpreter,
        learner.as_mut(),
    )
    .unwrap();

    let args = [
        "--scene",
        "study-wide",
        "--norm",
        "adaptive",
        "--beta",
        "10",
        "--waypoints",
        "11",
    ];
    let (ok, out, err) = amend_step(&args, &json!({ "corrections": [c1] }));
    assert!(ok, "{err}");
    let one: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(one["norm"], "adaptive");
    assert_eq!(one["earlier"].as_array().unwrap().len(), 1);
    assert!(
        one["corrected"]["waypoints"].is_array(),
        "xibar under its own key"
    );
    let request = json!({
        "corrections": [c2],
        "plan": one["plan"]["trajectory"],
        "history": one["history"],
        "earlier": one["earlier"],
    });
    let (ok, out, err) = amend_step(&args, &request);
    assert!(ok, "{err}");
    let two: Value = serde_json::from_str(&out).unwrap();
    let p: Vec<f64> = serde_json::from_value(two["belief"]["probabilities"].clone()).unwrap();
    assert_eq!(p, s2.belief.as_ref().unwrap().probabilities);
    assert_ne!(
        p,
        s1.belief.as_ref().unwrap().probabilities,
        "the belief moved"
    );
    let weights: Vec<f64> = serde_json::from_value(two["weights"].clone()).unwrap();
    assert_eq!(weights, s2.weights);
    let plan: Trajectory = serde_json::from_value(two["plan"]["trajectory"].clone()).unwrap();
    assert_eq!(plan, s2.plan.trajectory);
}

#[test]
fn bad_steps_are_refused_with_the_reason() {
    let request = json!({"corrections": [{"index": 5, "q": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]}]});
    let cases: [(&[&str], Value, &str); 6] = [
        (
            &["--scene", "study-wide", "--norm", "velocity"],
            json!({"corrections": [], "earlier": [{"trajectory": {"waypoints": [[0.0], [0.0], [0.0]]}, "corrections": []}]}),
            "only --norm adaptive reads",
        ),
        (
            &[
                "--scene",
                "study-wide",
                "--norm",
                "velocity",
                "--learner",
                "bayes",
            ],
            request.clone(),
            "unknown learner 'bayes'",
        ),
        (
            &["--scene", "nowhere", "--norm", "velocity"],
            request.clone(),
            "neither a built-in scene (study-wide, study-conflict, prior-art, practice, study-wide-taught, study-conflict-taught) nor an existing file",
        ),
        (
            &[
                "--scene",
                "study-wide",
                "--norm",
                "velocity",
                "--beta",
                "-1",
            ],
            request.clone(),
            "beta",
        ),
        (
            &["--scene", "study-wide", "--norm", "velocity"],
            json!({"corrections": [], "weights": [0, 0, 0], "history": [{"phi": [0, 0, 0], "phi_corrected": [0, 0, 0]}]}),
            "either weights or history",
        ),
        (
            &["--scene", "study-wide", "--norm", "velocity"],
            json!({"corrections": [{"index": 5, "q": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]}], "weights": [1.0]}),
            "1 weights given, expected 3",
        ),
    ];
    for (args, request, needle) in cases {
        let (ok, out, err) = amend_step(args, &request);
        assert!(!ok, "{args:?} should fail");
        assert!(out.is_empty(), "partial output: {out}");
        assert!(err.contains(needle), "{args:?}: {err:?} lacks {needle:?}");
    }
}

/// The README's correction (waypoint 10 of 21) on study-conflict, learning the table, over
/// the table, the laptop and the cup with `one-feature`: the choice is the argmax of
/// |d_k| / r_k recomputed here from the printed phi and the features' declared ranges (read
/// from the robot crate, not from the answer), and it is the table, which the correction
/// changed most for its range, not a feature that is flat along the plan.
#[test]
fn one_feature_picks_the_feature_changed_most_for_its_range() {
    let features = ["table", "over_table", "laptop", "cup"];
    let request =
        json!({"corrections": [{"index": 10, "q": [4.3, 2.6, 0.0, 2.0, -1.6, 2.6, 0.0]}]});
    let args = [
        "--scene",
        "study-conflict",
        "--norm",
        "velocity",
        "--learner",
        "one-feature",
        "--features",
        "table,over_table,laptop,cup",
    ];
    let (ok, out, err) = amend_step(&args, &request);
    assert!(ok, "{err}");
    let answer: Value = serde_json::from_str(&out).unwrap();
    let phi: Vec<f64> = serde_json::from_value(answer["phi"].clone()).unwrap();
    let phi_bar: Vec<f64> = serde_json::from_value(answer["phi_corrected"].clone()).unwrap();

    let robot = Arc::new(Robot::jaco2());
    let scene = Scene::builtin("study-conflict", &robot).unwrap();
    let set = amend_robot::FeatureSet::from_scene(robot, &scene);
    let ranges: Vec<f64> = features
        .iter()
        .map(|n| set.scales()[set.index(n).unwrap()])
        .collect();
    let printed: Vec<f64> = serde_json::from_value(answer["ranges"].clone()).unwrap();
    assert_eq!(printed, ranges, "the ranges used are printed");
    let scores: Vec<f64> = phi
        .iter()
        .zip(&phi_bar)
        .zip(&ranges)
        .map(|((p, c), r)| ((c - p) / r).abs())
        .collect();
    let printed: Vec<f64> = serde_json::from_value(answer["update"]["scores"].clone()).unwrap();
    for (a, b) in printed.iter().zip(&scores) {
        assert!(
            (a - b).abs() <= 1e-15 * b.abs().max(1.0),
            "{printed:?} vs {scores:?}"
        );
    }
    let best = (0..4)
        .max_by(|a, b| scores[*a].total_cmp(&scores[*b]))
        .unwrap();
    assert_eq!(answer["update"]["feature"], json!(best));
    assert_eq!(features[best], "table", "scores {scores:?}");
    let changed: Vec<f64> = serde_json::from_value(answer["update"]["change"].clone()).unwrap();
    for (k, c) in changed.iter().enumerate() {
        assert_eq!(
            *c != 0.0,
            k == best,
            "only the chosen weight moves: {changed:?}"
        );
    }
    // xi is printed beside xibar, each under its own key.
    assert_eq!(answer["planned"]["waypoints"].as_array().unwrap().len(), 21);
    assert_eq!(
        answer["corrected"]["waypoints"].as_array().unwrap().len(),
        21
    );
}

/// The passive-aggressive learners print the loss and the step they took, and PA-I's step
/// is capped at C = beta.
#[test]
fn passive_aggressive_prints_its_loss_and_step() {
    let request =
        json!({"corrections": [{"index": 10, "q": [4.3, 2.6, 0.0, 2.0, -1.6, 2.6, 0.0]}]});
    let mut steps = Vec::new();
    for learner in ["passive-aggressive", "passive-aggressive-i"] {
        let args = [
            "--scene",
            "study-wide",
            "--norm",
            "velocity",
            "--learner",
            learner,
            "--beta",
            "1",
        ];
        let (ok, out, err) = amend_step(&args, &request);
        assert!(ok, "{learner}: {err}");
        let answer: Value = serde_json::from_str(&out).unwrap();
        let update = &answer["update"];
        let phi: Vec<f64> = serde_json::from_value(answer["phi"].clone()).unwrap();
        let phi_bar: Vec<f64> = serde_json::from_value(answer["phi_corrected"].clone()).unwrap();
        let d: Vec<f64> = phi_bar.iter().zip(&phi).map(|(a, b)| a - b).collect();
        let e = answer["efficiency_change"].as_f64().unwrap();
        // From w = 0 the loss is the efficiency change alone.
        assert_eq!(update["loss"].as_f64().unwrap(), e, "{learner}");
        let tau = update["step_size"].as_f64().unwrap();
        let squared: f64 = d.iter().map(|v| v * v).sum();
        let plain = e.max(0.0) / squared;
        let want = if learner == "passive-aggressive" {
            plain
        } else {
            plain.min(1.0)
        };
        assert!(
            (tau - want).abs() <= 1e-12 * want.max(1.0),
            "{learner}: {tau} vs {want}"
        );
        steps.push(tau);
    }
    assert!(steps[1] <= 1.0 && steps[1] <= steps[0], "{steps:?}");
}

/// A correction outside the joint limits, or at the goal, is refused with the joint, its
/// value and its limits (or the interior range), and nothing is printed; the goal's message
/// names no flag this command lacks.
#[test]
fn corrections_outside_the_limits_or_at_the_goal_are_refused() {
    let args = ["--scene", "study-wide", "--norm", "velocity"];
    // Joint 4 of the JACO2 lies in [0.5236, 5.7596] rad (kinova-ros's j2s7s300 URDF).
    let below = json!({"corrections": [{"index": 10, "q": [4.3, 2.6, 0.0, 0.3, -1.6, 2.6, 0.0]}]});
    let (ok, out, err) = amend_step(&args, &below);
    assert!(!ok && out.is_empty(), "{out}");
    for needle in [
        "corrections[0] (waypoint 10)",
        "is 0.3",
        "0.5235",
        "nothing was learned",
    ] {
        assert!(err.contains(needle), "{err:?} lacks {needle:?}");
    }
    let goal = json!({"corrections": [{"index": 20, "q": [4.3, 2.6, 0.0, 2.0, -1.6, 2.6, 0.0]}]});
    let (ok, out, err) = amend_step(&args, &goal);
    assert!(!ok && out.is_empty(), "{out}");
    assert!(err.contains("the goal is fixed"), "{err}");
    assert!(err.contains("1..=19"), "{err}");
    assert!(!err.contains("--free-goal"), "{err}");
}

/// `--help` names every learner with a line on what it does.
#[test]
fn help_lists_every_learner() {
    let out = Process::new(env!("CARGO_BIN_EXE_amend"))
        .args(["step", "--help"])
        .output()
        .unwrap();
    let help = String::from_utf8(out.stdout).unwrap();
    for spec in LearnerSpec::all() {
        let name = spec.label();
        assert!(
            help.lines().any(|l| l.trim_start().starts_with(&name)),
            "{name} missing from --help:\n{help}"
        );
    }
}

/// Four corrections of joint 2 close together, read under a wide kernel, overshoot far between
/// them (the kernel interpolates every pinned point exactly): the extrapolated xibar leaves
/// the joint's limits, and the step is refused with the waypoint, the joint and its limits.
#[test]
fn an_extrapolation_outside_the_limits_is_refused() {
    let first = json!({"corrections": [{"index": 10, "q": [4.3, 2.6, 0.0, 2.0, -1.6, 2.6, 0.0]}]});
    let (ok, out, err) = amend_step(&["--scene", "study-wide", "--norm", "velocity"], &first);
    assert!(ok, "{err}");
    let answer: Value = serde_json::from_str(&out).unwrap();
    let plan: Trajectory = serde_json::from_value(answer["planned"].clone()).unwrap();
    let corrections: Vec<Correction> = [(13, 0.5), (15, 0.3), (18, 0.8), (19, -0.2)]
        .into_iter()
        .map(|(t, by)| correction_at(&plan, t, 1, by))
        .collect();
    for c in &corrections {
        Robot::jaco2().check_configuration(&c.q).unwrap();
    }
    let request = json!({"plan": plan, "corrections": corrections});
    let (ok, out, err) = amend_step(&["--scene", "study-wide", "--norm", "rbf:5"], &request);
    assert!(!ok && out.is_empty(), "{out}");
    for needle in [
        "xibar leaves the joint limits at waypoint",
        "j2s7s300_joint_2",
        "0.8203",
        "nothing was learned",
    ] {
        assert!(err.contains(needle), "{err:?} lacks {needle:?}");
    }
    // The same corrections under the velocity norm stay inside and are learned from.
    let (ok, _, err) = amend_step(&["--scene", "study-wide", "--norm", "velocity"], &request);
    assert!(ok, "{err}");
}
