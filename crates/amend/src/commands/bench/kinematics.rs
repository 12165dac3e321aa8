//! `amend bench kinematics`: FK plus Jacobian (against the `k` crate in a build with
//! `--features bench-k`), the features with their gradients, and collision distances, on the
//! JACO2.

use std::sync::Arc;
use std::time::Duration;

use amend_core::Trajectory;
use amend_robot::{Contacts, FeatureSet, Robot, Scene};
use anyhow::Result;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::timing::{Measurement, measure};
use amend_sim::machine::Machine;

/// Time the kinematics and the features on the built-in JACO2.
///
/// 1. Tip pose plus the 6 x 7 tip Jacobian, ours (`tip_pose_and_jacobian`, into a reusable
///    buffer), cycling through 256 random configurations; the median time per configuration.
///    Also ours with every link's frame (`forward_kinematics` into `Frames`, then
///    `tip_jacobian`). Against the `k` crate (set positions, update transforms, end transform,
///    jacobian) on the same configurations, with the ratio, only in a build with
///    `--features bench-k`: k is a reference crate with its own nalgebra, kept out of the
///    default build.
/// 2. All features of a scene with their gradients over a 41-waypoint trajectory (random
///    perturbations of the straight line), for the study-wide and the prior-art scenes with
///    their own settings (1 sample per segment, the default), then with 4 sub-steps per
///    segment (the prior art's).
/// 3. Collision distances of all capsules to the prior-art scene's solid boxes, with gradients.
///
/// Single-threaded. Takes about 10 seconds.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    timing: super::TimingArgs,
}

#[derive(Serialize)]
struct Report {
    benchmark: &'static str,
    machine: Machine,
    /// `tip_pose_and_jacobian`.
    fk_jacobian_ours: Measurement,
    /// `forward_kinematics` (every link) then `tip_jacobian`.
    fk_all_frames_jacobian_ours: Measurement,
    /// The `k` crate on the same configurations; null in a build without `--features bench-k`
    /// (not measured).
    k: Option<KComparison>,
    features: Vec<FeatureRow>,
    collision: Measurement,
    collision_pairs: usize,
}

#[derive(Serialize)]
struct KComparison {
    /// k's tip pose and Jacobian.
    fk_jacobian_k: Measurement,
    /// k median / ours median (`tip_pose_and_jacobian`).
    speedup_over_k: f64,
    /// k median / ours median (every link's frame, then the tip Jacobian).
    all_frames_speedup_over_k: f64,
    /// Largest difference between the two tip positions over the configurations, metres.
    max_position_difference: f64,
}

#[derive(Serialize)]
struct FeatureRow {
    scene: String,
    features: usize,
    waypoints: usize,
    substeps: usize,
    values_and_gradients: Measurement,
    values_only: Measurement,
}

/// Runs the benchmark.
pub fn run(args: Args) -> Result<()> {
    let budget = args.timing.budget(1.0)?;
    let robot = Arc::new(Robot::jaco2());
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let configurations: Vec<Vec<f64>> = (0..256)
        .map(|_| {
            robot
                .joints()
                .iter()
                .map(|j| {
                    j.limits.map_or(rng.random_range(-3.0..3.0), |l| {
                        rng.random_range(l.lower..l.upper)
                    })
                })
                .collect()
        })
        .collect();

    // Ours.
    let mut frames = robot.frames();
    let mut jacobian = robot.jacobian_buffer();
    let mut cycle = configurations.iter().cycle();
    let fk_jacobian_ours = measure(budget, || {
        let q = cycle.next().expect("256 configurations");
        let tip = robot
            .tip_pose_and_jacobian(q, &mut jacobian)
            .expect("7 values, 7 columns");
        tip.translation.x + jacobian[(0, 0)]
    });
    let mut cycle = configurations.iter().cycle();
    let fk_all_frames_jacobian_ours = measure(budget, || {
        let q = cycle.next().expect("256 configurations");
        robot.forward_kinematics(q, &mut frames).expect("7 values");
        robot
            .tip_jacobian(&frames, &mut jacobian)
            .expect("7 columns");
        jacobian[(0, 0)]
    });

    let k = k_baseline(&robot, &configurations, budget)?;

    let mut features = Vec::new();
    let mut collision = None;
    // None: the scene's own settings (the target's case); Some(m): m sub-steps per segment.
    let runs = [
        ("study-wide", None),
        ("prior-art", None),
        ("study-wide", Some(4)),
        ("prior-art", Some(4)),
    ];
    for (name, substeps) in runs {
        let mut scene = Scene::builtin(name, &robot)?;
        if let Some(substeps) = substeps {
            let settings = amend_robot::FeatureSettings {
                substeps,
                ..scene.feature_settings().clone()
            };
            scene = scene.with_feature_settings(settings)?;
        }
        let set = FeatureSet::from_scene(robot.clone(), &scene);
        let n = 41;
        let line = Trajectory::straight_line(scene.start(), scene.goal(), n)?;
        let xi: Vec<f64> = line
            .as_flat()
            .iter()
            .map(|v| v + rng.random_range(-0.1..0.1))
            .collect();
        let mut ws = set.workspace();
        let mut values = vec![0.0; set.len()];
        let mut gradients = vec![0.0; set.len() * xi.len()];
        let values_and_gradients = measure(budget, || {
            set.values_and_gradients(&xi, &mut ws, &mut values, &mut gradients)
                .expect("sizes fit");
            gradients[0]
        });
        let values_only = measure(budget, || {
            set.values(&xi, &mut ws, &mut values).expect("sizes fit");
            values[0]
        });
        features.push(FeatureRow {
            scene: name.into(),
            features: set.len(),
            waypoints: n,
            substeps: set.substeps(),
            values_and_gradients,
            values_only,
        });
        if name == "prior-art" && collision.is_none() {
            let model = scene.collision_model();
            let mut contacts = Contacts::new(&robot);
            let q = line.waypoint(n / 2).to_vec();
            let pairs = robot.capsules().len() * model.obstacles().len();
            collision = Some((
                measure(budget, || {
                    // A margin that reports every pair, so each one is computed in full.
                    model
                        .distances(&robot, &q, 10.0, &mut contacts)
                        .expect("7 values");
                    contacts.contacts().len()
                }),
                pairs,
            ));
        }
    }
    let (collision, collision_pairs) = collision.expect("the prior-art scene was timed");

    let report = Report {
        benchmark: "kinematics",
        machine: Machine::this(),
        k: k.map(|k| KComparison {
            speedup_over_k: k.tip.median_ns / fk_jacobian_ours.median_ns,
            all_frames_speedup_over_k: k.tip.median_ns / fk_all_frames_jacobian_ours.median_ns,
            fk_jacobian_k: k.tip,
            max_position_difference: k.max_position_difference,
        }),
        fk_jacobian_ours,
        fk_all_frames_jacobian_ours,
        features,
        collision,
        collision_pairs,
    };
    if args.timing.json {
        return super::print_json(&report);
    }
    let mut text = format!("{}\nJACO2, one thread, medians\n\n", report.machine.line());
    let ours = report.fk_jacobian_ours.median_ns;
    let all_frames = report.fk_all_frames_jacobian_ours.median_ns;
    match &report.k {
        Some(k) => text.push_str(&format!(
            "tip pose + 6x7 Jacobian   ours {ours:>8.1} ns   k {:>8.1} ns   ours is {:.1}x faster (positions agree to {:.1e} m)\n  with every link's frame ours {all_frames:>8.1} ns   ours is {:.1}x faster\n\n",
            k.fk_jacobian_k.median_ns,
            k.speedup_over_k,
            k.max_position_difference,
            k.all_frames_speedup_over_k,
        )),
        None => text.push_str(&format!(
            "tip pose + 6x7 Jacobian   ours {ours:>8.1} ns\n  with every link's frame ours {all_frames:>8.1} ns\n  (no baseline: the k crate is timed only in a build with --features bench-k,\n  cargo run --release --features bench-k -- bench kinematics)\n\n"
        )),
    }
    for row in &report.features {
        text.push_str(&format!(
            "features, {:<10} {} features, n = {}, {} sample(s) per segment: values + gradients {:>7.2} us, values only {:>7.2} us\n",
            row.scene,
            row.features,
            row.waypoints,
            row.substeps,
            row.values_and_gradients.median_ns / 1e3,
            row.values_only.median_ns / 1e3
        ));
    }
    text.push_str(&format!(
        "\ncollision distances + gradients, {} capsule-box pairs: {:.2} us\n",
        report.collision_pairs,
        report.collision.median_ns / 1e3
    ));
    crate::commands::print_all(&text)
}

/// The `k` crate's tip pose and Jacobian on the same configurations.
struct KBaseline {
    tip: Measurement,
    /// Largest difference from our tip positions, metres.
    max_position_difference: f64,
}

/// Times the `k` crate (set positions, update transforms, end transform, jacobian) from the
/// same JACO2 description, and compares its tip positions with ours.
#[cfg(feature = "bench-k")]
fn k_baseline(
    robot: &Robot,
    configurations: &[Vec<f64>],
    budget: Duration,
) -> Result<Option<KBaseline>> {
    // k reads URDF from files only (through its own urdf-rs).
    let path = std::env::temp_dir().join(format!("amend-bench-jaco2-{}.urdf", std::process::id()));
    std::fs::write(&path, amend_robot::JACO2_URDF)?;
    let chain = k::Chain::<f64>::from_urdf_file(&path);
    std::fs::remove_file(&path)?;
    let chain = chain.map_err(|e| anyhow::anyhow!("k cannot read the JACO2 description: {e}"))?;
    let end = chain
        .find_link(amend_robot::JACO2_TIP)
        .ok_or_else(|| anyhow::anyhow!("k cannot find the JACO2 tip"))?
        .clone();
    let arm = k::SerialChain::from_end(&end);
    let mut cycle = configurations.iter().cycle();
    let tip = measure(budget, || {
        let q = cycle.next().expect("256 configurations");
        arm.set_joint_positions_unchecked(q);
        arm.update_transforms();
        let tip = arm.end_transform();
        let j = k::jacobian(&arm);
        tip.translation.x + j[(0, 0)]
    });
    let mut max_position_difference: f64 = 0.0;
    for q in configurations {
        arm.set_joint_positions_unchecked(q);
        arm.update_transforms();
        let theirs = arm.end_transform().translation.vector;
        let ours = robot.tip_pose(q)?.translation.vector;
        for a in 0..3 {
            max_position_difference = max_position_difference.max((ours[a] - theirs[a]).abs());
        }
    }
    Ok(Some(KBaseline {
        tip,
        max_position_difference,
    }))
}

/// Without `--features bench-k` there is no baseline to time.
#[cfg(not(feature = "bench-k"))]
fn k_baseline(
    _robot: &Robot,
    _configurations: &[Vec<f64>],
    _budget: Duration,
) -> Result<Option<KBaseline>> {
    Ok(None)
}
