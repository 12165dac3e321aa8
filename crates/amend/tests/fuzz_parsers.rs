//! Every parser of outside data, fed mutated copies of the repository's own valid files: no
//! panic, and every refusal an error with a message (docs/RELIABILITY.md).
//!
//! A case is a seed file and one to eight mutations (proptest generates and shrinks them):
//! a byte overwritten, a range deleted or duplicated, a token inserted from a dictionary of
//! values that parsers get wrong (NaN, 1e999, 2^64, brackets, quotes, XML tags, NUL, a
//! multi-byte character), or the text cut short. The mutated bytes are read as UTF-8 with
//! invalid sequences replaced, as a file read by the programs would be refused earlier.
//!
//! CI runs 256 cases per target; `PROPTEST_CASES=N` runs N, and `FUZZ_SECONDS=S` runs each
//! target for S seconds, in batches of fresh cases (tests/common/mutation.rs), e.g.
//! `FUZZ_SECONDS=600 cargo test --release -p amend --test fuzz_parsers -- --test-threads 2`.

use std::io::Write;

use amend_core::{
    Correction, CustomKernel, CustomMetric, Goal, Interpretation, LearnerSpec, Norm, Trajectory,
    extrapolate,
};
use amend_robot::{JACO2_BASE, JACO2_TIP, JACO2_URDF, Robot, Scene};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

mod common;
use common::mutation::run;

/// A refusal must say something.
fn said<E: std::fmt::Display>(result: Result<(), E>) -> Result<(), TestCaseError> {
    if let Err(e) = result {
        let message = e.to_string();
        prop_assert!(!message.trim().is_empty(), "an error without a message");
    }
    Ok(())
}

const SCENES: &[&str] = &[
    include_str!("../../../scenes/study_wide.toml"),
    include_str!("../../../scenes/study_conflict.toml"),
    include_str!("../../../scenes/prior_art.toml"),
];

const EXPERIMENTS: &[&str] = &[
    include_str!("../../../experiments/paper.toml"),
    include_str!("../../../experiments/quick.toml"),
    include_str!("../../../experiments/learners.toml"),
    include_str!("../../../experiments/ablations/passive-aggressive.toml"),
];

const REQUESTS: &[&str] = &[
    r#"{"trajectory": {"waypoints": [[0, 0], [0, 0], [0, 0], [0, 0], [0, 0]]}, "corrections": [{"index": 2, "q": [1, -2]}]}"#,
    r#"{"trajectory": {"waypoints": [[0.1], [0.2], [0.3], [0.4], [0.5], [0.6]]}, "corrections": [{"index": 1, "q": [1]}, {"index": 4, "q": [-0.5]}]}"#,
];

const MATRICES: &[&str] = &[
    "[[2, -1, 0, 0, 0], [-1, 2, -1, 0, 0], [0, -1, 2, -1, 0], [0, 0, -1, 2, -1], [0, 0, 0, -1, 2]]",
    "[[1, 0.5, 0.1, 0, 0], [0.5, 1, 0.5, 0.1, 0], [0.1, 0.5, 1, 0.5, 0.1], [0, 0.1, 0.5, 1, 0.5], [0, 0, 0.1, 0.5, 1]]",
];

const NAMES: &[&str] = &[
    "rbf:3",
    "rbf:15%",
    "velocity",
    "adaptive:euclidean,velocity,rbf:2.5",
    "kalman:0.01",
    "confidence:2",
    "passive-aggressive",
];

const CSV: &[&str] = &[concat!(
    "experiment,scene,types,instances,hidden,environment,norm,learner,beta,user,iteration,",
    "normalized_cost,true_cost,weight_error,regret,corrected_index,plan_success,plan_status,",
    "weights,confidence,updated_feature,weight_sd,update_alignment,interpretation_error,",
    "belief_mode,belief\n",
    "sim,random,1,1,0,0,adaptive,gradient,3.1622776601683795,largest,0,1,0.5,1,0,,true,",
    "converged,0,,,,,,,\n",
    "sim,random,1,1,0,0,adaptive,gradient,3.1622776601683795,largest,1,0.4,0.2,0.3,0.4,10,true,",
    "converged,-0.25,,,,0.9,0.5,velocity,euclidean=0.500000 velocity=0.500000\n",
)];

const URDF_SEEDS: &[&str] = &[JACO2_URDF];

#[test]
fn urdf() {
    run("urdf", URDF_SEEDS, |text| {
        said(Robot::from_urdf_str(&text, JACO2_BASE, JACO2_TIP).map(|_| ()))?;
        Ok(())
    });
}

#[test]
fn scene_toml() {
    run("scene_toml", SCENES, |text| {
        let robot = Robot::jaco2();
        said(Scene::from_toml_str(&text, &robot).map(|_| ()))?;
        Ok(())
    });
}

#[test]
fn experiment_config() {
    run("experiment_config", EXPERIMENTS, |text| {
        said(amend_sim::ExperimentConfig::from_toml_str(&text, "fuzz.toml").map(|_| ()))?;
        Ok(())
    });
}

const STUDY_PROTOCOL_SEEDS: &[&str] = &[include_str!("../../amend-study/protocols/paper.toml")];

#[test]
fn study_protocol() {
    run("study_protocol", STUDY_PROTOCOL_SEEDS, |text| {
        said(amend_study::protocol::Protocol::from_toml_str(&text, "fuzz.toml").map(|_| ()))?;
        Ok(())
    });
}

/// The `amend extrapolate` request, extrapolated under a metric, a kernel and adaptive.
#[test]
fn extrapolate_request() {
    run("extrapolate_request", REQUESTS, |text| {
        #[derive(serde::Deserialize)]
        struct Request {
            trajectory: Trajectory,
            corrections: Vec<Correction>,
        }
        match serde_json::from_str::<Request>(&text) {
            Err(e) => said::<serde_json::Error>(Err(e))?,
            Ok(r) => {
                for norm in [Norm::velocity(), Norm::rbf(3.0).unwrap()] {
                    for goal in [Goal::Fixed, Goal::Free] {
                        said(extrapolate(&r.trajectory, &r.corrections, &norm, goal).map(|_| ()))?;
                    }
                }
                let mut adaptive = Interpretation::adaptive().start(&[]).unwrap();
                said(
                    adaptive
                        .interpret(&r.trajectory, &r.corrections, Goal::Fixed)
                        .map(|_| ()),
                )?;
            }
        }
        Ok(())
    });
}

#[test]
fn norm_matrix() {
    run("norm_matrix", MATRICES, |text| {
        match serde_json::from_str::<Vec<Vec<f64>>>(&text) {
            Err(e) => said::<serde_json::Error>(Err(e))?,
            Ok(rows) => {
                said(CustomMetric::from_rows(rows.clone()).map(|_| ()))?;
                said(CustomKernel::from_rows(rows).map(|_| ()))?;
            }
        }
        Ok(())
    });
}

#[test]
fn names() {
    run("names", NAMES, |text| {
        said(text.parse::<Interpretation>().map(|_| ()))?;
        said(text.parse::<LearnerSpec>().map(|_| ()))?;
        Ok(())
    });
}

/// A results CSV being resumed.
#[test]
fn results_csv() {
    run("results_csv", CSV, |text| {
        let mut file = tempfile::NamedTempFile::new().unwrap();
        file.write_all(text.as_bytes()).unwrap();
        said(amend_sim::results::read_rows(file.path()).map(|_| ()))?;
        Ok(())
    });
}
