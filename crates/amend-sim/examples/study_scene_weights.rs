//! Can every weight a study scene asks its participants to teach be learned? For each scene
//! file given (it needs `[preferences]`, the weights taught):
//!
//! - the loader test's soundness checks on the straight line and how close it comes to the
//!   laptop, and the feature test's waypoint-independence bounds on the scene;
//! - the taught features on the straight line and on xi* (the optimum under the taught
//!   weights), and which of them are active (non-zero) there;
//! - the weight error reachable with ideal corrections: a noise-free `largest` user correcting
//!   toward xi*, the paper's gradient learner, under each study norm, at the tuned beta and a
//!   grid of others; the weight error (cosine distance to the taught weights) after each
//!   requested number of corrections, and which features are active on the trajectories the
//!   learner sees (its plans xi_i and the extrapolated corrections xibar_i);
//! - the study analogue: noisy simulated participants (`largest` and `anywhere`, 0.03 rad, 5
//!   corrections each), their final normalised cost (the mean over participants and its
//!   standard error) and their mean normalised cost over corrections 1..5, per norm.
//!
//! beta per norm is tuned as the sweep's study pilot tunes it (noise-free `largest`, 5
//! corrections, the lowest mean normalised cost over corrections 1..5 and over all the scenes
//! given), unless `--beta` gives it.
//!
//! ```text
//! cargo run --release -p amend-sim --example study_scene_weights -- [OPTIONS] SCENE.toml...
//!
//! --iterations N,N,...      ideal corrections; the weight error is reported after each
//!                           (the runs go to the largest; default 20)
//! --participants P          study analogue participants per user model (default 3; 0 skips)
//! --beta euclidean=B,velocity=B   the betas, instead of tuning them
//! --grid B,B,...            the ideal runs' betas besides the tuned one (default 10..10000)
//! ```
//!
//! The tables of docs/STUDIO.md ("The study scenes: which taught weights can be learned"):
//!
//! ```text
//! cargo run --release -p amend-sim --example study_scene_weights -- \
//!     --iterations 20,40 --participants 30 scenes/study_wide.toml scenes/study_conflict.toml
//! cargo run --release -p amend-sim --example study_scene_weights -- \
//!     --iterations 20,40 --participants 30 \
//!     scenes/study_wide_taught.toml scenes/study_conflict_taught.toml
//! ```

use std::sync::Arc;

use amend_core::{Correction, Interpretation, LearnerSpec, Trajectory};
use amend_learn::{Reference, SceneTask, Task, step_interpreted};
use amend_plan::TaskSettings;
use amend_robot::{Contacts, FeatureSet, FeatureSettings, Robot, Scene};
use amend_sim::runner::Silent;
use amend_sim::{Learning, SimulatedUser, UserModel, run};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// Waypoints and planner restarts of every task, as the studio's.
const WAYPOINTS: usize = 21;
const RESTARTS: usize = 6;
const NORMS: [&str; 2] = ["euclidean", "velocity"];
/// A feature is active on a set of trajectories if its largest |phi| exceeds this.
const ACTIVE: f64 = 1e-6;
/// The study analogue: corrections per participant and the user's noise (radians).
const STUDY_CORRECTIONS: usize = 5;
const STUDY_NOISE: f64 = 0.03;
/// The pilot's betas: 11 log-spaced values from 0.1 to 10000.
const PILOT_BETAS: usize = 11;

type Error = Box<dyn std::error::Error + Send + Sync>;

struct Options {
    scenes: Vec<String>,
    /// Report the weight error after each of these many ideal corrections (ascending).
    checkpoints: Vec<usize>,
    participants: u64,
    betas: Option<Vec<(String, f64)>>,
    grid: Vec<f64>,
}

fn comma_list<T: std::str::FromStr>(text: &str) -> Result<Vec<T>, T::Err> {
    text.split(',').map(str::parse).collect()
}

fn options() -> Result<Options, Error> {
    let mut options = Options {
        scenes: Vec::new(),
        checkpoints: vec![20],
        participants: 3,
        betas: None,
        grid: vec![10.0, 30.0, 100.0, 300.0, 1000.0, 3000.0, 10000.0],
    };
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{arg} needs a value"));
        match arg.as_str() {
            "--iterations" => {
                let mut checkpoints: Vec<usize> = comma_list(&value()?)?;
                checkpoints.sort_unstable();
                checkpoints.dedup();
                if checkpoints.first() == Some(&0) {
                    return Err("--iterations must be >= 1".into());
                }
                options.checkpoints = checkpoints;
            }
            "--participants" => options.participants = value()?.parse()?,
            "--beta" => {
                let mut betas = Vec::new();
                for pair in value()?.split(',') {
                    let (norm, beta) = pair.split_once('=').ok_or("--beta norm=B,norm=B")?;
                    betas.push((norm.to_string(), beta.parse()?));
                }
                options.betas = Some(betas);
            }
            "--grid" => options.grid = comma_list(&value()?)?,
            _ if arg.starts_with("--") => return Err(format!("unknown option {arg}").into()),
            _ => options.scenes.push(arg),
        }
    }
    if options.scenes.is_empty() {
        return Err("give one or more scene TOML files".into());
    }
    Ok(options)
}

/// A scene with its task (the taught features) and the reference the learning is judged by.
struct StudyScene {
    path: String,
    scene: Scene,
    task: SceneTask,
    reference: Reference,
}

/// The loader test's checks on the straight line (no contact within 5 cm, tip 0.2 m above the
/// table, cup upright), the least capsule clearance, and the closest horizontal approach of the
/// tip to the laptop against the scene tests' conditions.
fn soundness(robot: &Robot, scene: &Scene) -> String {
    let model = scene.collision_model();
    let mut contacts = Contacts::new(robot);
    let mut problems = Vec::new();
    let mut closest = f64::INFINITY;
    let mut lowest_clearance = f64::INFINITY;
    for t in 0..=40 {
        let s = t as f64 / 40.0;
        let q: Vec<f64> = scene
            .start()
            .iter()
            .zip(scene.goal())
            .map(|(a, b)| a + s * (b - a))
            .collect();
        model.distances(robot, &q, 0.10, &mut contacts).unwrap();
        for c in contacts.contacts() {
            lowest_clearance = lowest_clearance.min(c.distance);
        }
        if t % 2 == 0 {
            model.distances(robot, &q, 0.05, &mut contacts).unwrap();
            if !contacts.contacts().is_empty() {
                problems.push(format!("contact within 5 cm at s = {s}"));
            }
        }
        let pose = robot.tip_pose(&q).unwrap();
        if pose.translation.z <= scene.table().top() + 0.2 {
            problems.push(format!("tip low at s = {s}"));
        }
        let cup = pose.rotation * scene.feature_settings().cup_axis;
        if cup.z <= 0.99 {
            problems.push(format!("cup tilted at s = {s}"));
        }
        if let Some(laptop) = scene.laptop() {
            closest = closest.min((pose.translation.vector - laptop.shape.centre).xy().norm());
        }
    }
    problems.dedup();
    let radius = scene.laptop().map_or(f64::NAN, |l| l.radius);
    let clearance = if lowest_clearance.is_finite() {
        format!("{lowest_clearance:.3} m")
    } else {
        ">= 0.10 m".into()
    };
    let verdict = if problems.is_empty() {
        "sound".to_string()
    } else {
        problems.join(", ")
    };
    let laptop = if closest > radius {
        "clear of it: the wide test's condition"
    } else if closest < 0.2 * radius {
        "over it: the conflict test's condition"
    } else {
        "inside the radius"
    };
    format!(
        "straight line: {verdict}; least capsule clearance {clearance}; closest to laptop (xy) {closest:.3} m, radius {radius} ({laptop})"
    )
}

/// A smooth path from start to goal as the feature tests draw it: the straight line plus a bump
/// and a wiggle on every joint, `amplitude` radians at most, at `n` waypoints.
fn smooth_path(scene: &Scene, n: usize, amplitude: f64) -> Trajectory {
    use std::f64::consts::PI;
    let rows = (0..n)
        .map(|t| {
            let s = t as f64 / (n - 1) as f64;
            let line = scene.start().iter().zip(scene.goal());
            line.enumerate()
                .map(|(j, (a, b))| {
                    let j = j as f64;
                    a + s * (b - a)
                        + amplitude * ((j + 1.0) * 0.37).sin() * (PI * s).sin()
                        + 0.5 * amplitude * (j * 1.3).cos() * (3.0 * PI * s).sin()
                })
                .collect()
        })
        .collect();
    Trajectory::new(rows).unwrap()
}

/// The feature test `values_do_not_depend_on_the_number_of_waypoints` on this scene: the
/// largest |phi_a - phi_b| / scale of every feature but efficiency, for each of its pairs of
/// (waypoints, substeps), against its tolerance.
fn discretisation(robot: &Arc<Robot>, scene: &Scene) -> String {
    let with_substeps = |substeps| {
        let settings = FeatureSettings {
            substeps,
            ..scene.feature_settings().clone()
        };
        FeatureSet::from_scene(
            Arc::clone(robot),
            &scene.clone().with_feature_settings(settings).unwrap(),
        )
    };
    let mut worst_per_pair = Vec::new();
    let mut pass = true;
    for ((n_a, m_a), (n_b, m_b), tolerance) in [
        ((21, 1), (81, 1), 2e-3),
        ((41, 1), (81, 1), 5e-4),
        ((21, 4), (21, 1), 2e-3),
        ((41, 4), (41, 1), 5e-4),
    ] {
        let (a, b) = (with_substeps(m_a), with_substeps(m_b));
        let mut worst = (0.0f64, String::new());
        for amplitude in [0.0, 0.3, 0.6] {
            let phi_a = a.evaluate(&smooth_path(scene, n_a, amplitude)).unwrap();
            let phi_b = b.evaluate(&smooth_path(scene, n_b, amplitude)).unwrap();
            for (f, scale) in a.scales().iter().enumerate().skip(1) {
                let d = (phi_a[f] - phi_b[f]).abs() / scale;
                if d > worst.0 || d.is_nan() {
                    worst = (d, a.names()[f].to_string());
                }
            }
        }
        pass &= worst.0 < tolerance;
        worst_per_pair.push(format!("{:.1e} ({})", worst.0, worst.1));
    }
    format!(
        "waypoint-independence test: {} [{}]",
        if pass { "passes" } else { "FAILS" },
        worst_per_pair.join(", ")
    )
}

fn fmt_vec(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:7.3}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Each feature's largest |phi| over `phis`, or `-` if it is never active.
fn activity(names: &[String], phis: &[Vec<f64>]) -> String {
    names
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let max = phis.iter().map(|phi| phi[k].abs()).fold(0.0, f64::max);
            if max > ACTIVE {
                format!("{name} {max:.3}")
            } else {
                format!("{name} -")
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Where the tip goes along `xi`: its positions at five waypoints.
fn tip_path(robot: &Robot, xi: &Trajectory) -> String {
    let n = xi.len();
    [0, n / 4, n / 2, 3 * n / 4, n - 1]
        .iter()
        .map(|&t| {
            let p = robot.tip_pose(xi.waypoint(t)).unwrap().translation.vector;
            format!("({:.2},{:.2},{:.2})", p.x, p.y, p.z)
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// One run of ideal corrections.
struct IdealRun {
    norm: String,
    beta: f64,
    /// The weight error after each checkpoint's number of corrections.
    errors: Vec<f64>,
    /// The lowest weight error on the way, and after how many corrections.
    best_error: (f64, usize),
    weights: Vec<f64>,
    final_cost: f64,
    mean_cost: f64,
    /// phi of every plan xi_0 .. xi_N.
    plans: Vec<Vec<f64>>,
    /// phi of every extrapolated correction xibar_1 .. xibar_N.
    corrected: Vec<Vec<f64>>,
    /// ||xibar_1 - xi*|| / ||xi_0 - xi*||: how much of the way to xi* the first correction's
    /// extrapolation goes (below 1: closer than the plan it corrected).
    first_interpretation: f64,
}

/// The paper's loop with a noise-free `largest` user, keeping the features of every plan and
/// every extrapolation.
fn ideal(
    study: &StudyScene,
    norm: &str,
    beta: f64,
    checkpoints: &[usize],
) -> Result<IdealRun, Error> {
    let task = &study.task;
    let reference = &study.reference;
    let interpretation: Interpretation = norm.parse()?;
    let mut interpreter = interpretation.start(&[])?;
    let features = task.feature_names().len();
    let mut learner = LearnerSpec::Gradient.build(features, beta, &vec![0.0; features])?;
    let user = SimulatedUser {
        model: UserModel::Largest,
        noise: 0.0,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut xi = task.plan(learner.weights(), None).trajectory;
    let mut plans = vec![task.features(&xi)];
    let mut corrected = Vec::new();
    let mut errors = Vec::new();
    let mut best_error = (f64::INFINITY, 0);
    let mut costs = Vec::new();
    let mut first_interpretation = f64::NAN;
    let corrections = *checkpoints.last().expect("at least one checkpoint");
    for i in 1..=corrections {
        let correction: Correction =
            user.correct(task, &reference.truth, &reference.optimal, &xi, &mut rng);
        let outcome = step_interpreted(
            task,
            &xi,
            std::slice::from_ref(&correction),
            &mut interpreter,
            learner.as_mut(),
        )?;
        corrected.push(outcome.phi_corrected.clone());
        if i == 1 {
            first_interpretation =
                outcome.corrected.distance(&reference.optimal) / xi.distance(&reference.optimal);
        }
        xi = outcome.plan.trajectory;
        plans.push(task.features(&xi));
        let score = reference.score(task, learner.weights(), &xi);
        costs.push(score.normalized_cost);
        if score.weight_error < best_error.0 {
            best_error = (score.weight_error, i);
        }
        if checkpoints.contains(&i) {
            errors.push(score.weight_error);
        }
    }
    Ok(IdealRun {
        norm: norm.to_string(),
        beta,
        errors,
        best_error,
        weights: learner.weights().to_vec(),
        final_cost: *costs.last().unwrap(),
        mean_cost: costs.iter().sum::<f64>() / costs.len() as f64,
        plans,
        corrected,
        first_interpretation,
    })
}

/// One study-analogue run: (final, mean over corrections 1..=N) normalised cost.
fn study_run(
    study: &StudyScene,
    norm: &str,
    beta: f64,
    user: SimulatedUser,
    seed: u64,
) -> Result<(f64, f64), Error> {
    let learning = Learning {
        norm: norm.parse()?,
        candidates: Vec::new(),
        learner: LearnerSpec::Gradient,
        beta,
        user,
        iterations: STUDY_CORRECTIONS,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let records = run(
        &study.task,
        &study.reference,
        &learning,
        &mut rng,
        &mut Silent,
    )?;
    let after_corrections = &records[1..];
    let mean = after_corrections
        .iter()
        .map(|r| r.normalized_cost)
        .sum::<f64>()
        / after_corrections.len() as f64;
    Ok((records.last().unwrap().normalized_cost, mean))
}

/// beta for `norm` as the sweep's study pilot picks it: the lowest mean normalised cost of a
/// noise-free `largest` user over the pilot's betas, averaged over the scenes.
fn tune_beta(studies: &[StudyScene], norm: &str) -> f64 {
    let (low, high) = (0.1f64.ln(), 1e4f64.ln());
    let betas: Vec<f64> = (0..PILOT_BETAS)
        .map(|k| (low + (high - low) * k as f64 / (PILOT_BETAS - 1) as f64).exp())
        .collect();
    let user = SimulatedUser {
        model: UserModel::Largest,
        noise: 0.0,
    };
    let scored: Vec<(f64, f64)> = betas
        .par_iter()
        .map(|&beta| {
            let total: f64 = studies
                .iter()
                .map(|study| study_run(study, norm, beta, user, 0).unwrap().1)
                .sum();
            (total / studies.len() as f64, beta)
        })
        .collect();
    scored
        .into_iter()
        .fold((f64::INFINITY, f64::NAN), |best, s| {
            if s.0 < best.0 { s } else { best }
        })
        .1
}

fn main() -> Result<(), Error> {
    let options = options()?;
    let robot = Arc::new(Robot::jaco2());
    let settings = TaskSettings::default();
    let mut studies = Vec::new();
    for path in &options.scenes {
        let scene = Scene::from_file(path, &robot)?;
        let taught = SceneTask::from_preferences(
            Arc::clone(&robot),
            scene.clone(),
            settings.clone(),
            WAYPOINTS,
            RESTARTS,
        )?;
        let truth = taught.truth.ok_or("the scene has no [preferences]")?;
        let reference = Reference::new(&taught.task, &truth);
        studies.push(StudyScene {
            path: path.clone(),
            scene,
            task: taught.task,
            reference,
        });
    }

    let betas: Vec<(String, f64)> = match &options.betas {
        Some(given) => given.clone(),
        None => NORMS
            .iter()
            .map(|norm| (norm.to_string(), tune_beta(&studies, norm)))
            .collect(),
    };
    println!(
        "beta ({}): {}",
        if options.betas.is_some() {
            "given"
        } else {
            "tuned"
        },
        betas
            .iter()
            .map(|(norm, beta)| format!("{norm} {beta:.3}"))
            .collect::<Vec<_>>()
            .join(", ")
    );

    let checkpoints = &options.checkpoints;
    for study in &studies {
        let names = study.task.feature_names().to_vec();
        println!("\n== {} ({})", study.path, study.scene.name());
        println!("  {}", soundness(&robot, &study.scene));
        println!("  {}", discretisation(&robot, &study.scene));
        println!(
            "  features [{}], taught weights [{}]",
            names.join(", "),
            fmt_vec(&study.reference.learned_truth)
        );
        let initial = study.task.initial();
        for (what, xi) in [("straight", &initial), ("xi*", &study.reference.optimal)] {
            let phi = study.task.features(xi);
            println!(
                "  {what:>8}: phi [{}]  U {:.4}  tip {}",
                fmt_vec(&phi),
                amend_learn::metrics::true_cost(&study.task, &study.reference.truth, xi),
                tip_path(&robot, xi)
            );
            println!("  {:>8}  active: {}", "", activity(&names, &[phi]));
        }
        // The tuned (or given) beta first, then the grid's others.
        let runs: Vec<IdealRun> = NORMS
            .iter()
            .flat_map(|norm| {
                let chosen = betas.iter().find(|(n, _)| n == norm).map(|(_, b)| *b);
                let mut grid = options.grid.clone();
                if let Some(beta) = chosen {
                    grid.retain(|g| (g / beta - 1.0).abs() > 1e-6);
                    grid.insert(0, beta);
                }
                grid.into_iter().map(move |beta| (*norm, beta))
            })
            .collect::<Vec<_>>()
            .par_iter()
            .map(|&(norm, beta)| ideal(study, norm, beta, checkpoints).unwrap())
            .collect();
        println!(
            "  ideal corrections (largest, no noise): weight error (cosine distance) after {} corrections; * the study's beta",
            checkpoints
                .iter()
                .map(|c| c.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
        for norm in NORMS {
            let of_norm: Vec<&IdealRun> = runs.iter().filter(|r| r.norm == norm).collect();
            for (k, r) in of_norm.iter().enumerate() {
                println!(
                    "  {:>9} beta {:>8.1}{}: err {}  best {:.3} (after {:>2})  cost final {:.3} mean {:.3}  w [{}]",
                    r.norm,
                    r.beta,
                    if k == 0 { "*" } else { " " },
                    r.errors
                        .iter()
                        .map(|e| format!("{e:.3}"))
                        .collect::<Vec<_>>()
                        .join(" "),
                    r.best_error.0,
                    r.best_error.1,
                    r.final_cost,
                    r.mean_cost,
                    fmt_vec(&r.weights)
                );
            }
            let chosen = of_norm[0];
            println!(
                "  {:>9} first correction: ||xibar - xi*|| / ||xi0 - xi*|| = {:.3}",
                norm, chosen.first_interpretation
            );
            println!(
                "  {:>9} active on plans: {}; on xibar: {}",
                norm,
                activity(&names, &chosen.plans),
                activity(&names, &chosen.corrected)
            );
            let every_plan: Vec<Vec<f64>> = of_norm.iter().flat_map(|r| r.plans.clone()).collect();
            let every_xibar: Vec<Vec<f64>> =
                of_norm.iter().flat_map(|r| r.corrected.clone()).collect();
            println!(
                "  {:>9} (any beta) plans: {}; xibar: {}",
                norm,
                activity(&names, &every_plan),
                activity(&names, &every_xibar)
            );
        }
    }

    if options.participants > 0 {
        println!(
            "\nstudy analogue: {} participants per user model, noise {STUDY_NOISE} rad, {STUDY_CORRECTIONS} corrections; final normalised cost +- its standard error / mean over the corrections",
            options.participants
        );
        for study in &studies {
            for model in [UserModel::Largest, UserModel::Anywhere] {
                let mut line = format!("  {:<22} {:<8}", study.scene.name(), model.to_string());
                for (norm, beta) in &betas {
                    let user = SimulatedUser {
                        model,
                        noise: STUDY_NOISE,
                    };
                    let results: Vec<(f64, f64)> = (1..=options.participants)
                        .into_par_iter()
                        .map(|seed| study_run(study, norm, *beta, user, seed).unwrap())
                        .collect();
                    let n = results.len() as f64;
                    let final_cost = results.iter().map(|r| r.0).sum::<f64>() / n;
                    let spread = results
                        .iter()
                        .map(|r| (r.0 - final_cost).powi(2))
                        .sum::<f64>()
                        / (n - 1.0).max(1.0);
                    let standard_error = (spread / n).sqrt();
                    let mean_cost = results.iter().map(|r| r.1).sum::<f64>() / n;
                    line += &format!(
                        "  {norm} {final_cost:.3} +- {standard_error:.3} / {mean_cost:.3}"
                    );
                }
                println!("{line}");
            }
        }
    }
    Ok(())
}
