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
    assert_eq!(one["corrected"].as_array().unwrap().len(), 1);
    let request = json!({
        "corrections": [c2],
        "plan": one["plan"]["trajectory"],
        "history": one["history"],
        "corrected": one["corrected"],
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
            json!({"corrections": [], "corrected": [{"trajectory": {"waypoints": [[0.0], [0.0], [0.0]]}, "corrections": []}]}),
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
