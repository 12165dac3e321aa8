//! How the learning rate beta shapes a short study session: the paper's loop on the two study
//! scenes with simulated participants, for a grid of beta per norm.
//!
//! The studio needs one default beta per norm (`[beta]` in the protocol). A person gives at
//! most five corrections per norm, so a useful beta makes each of them visibly change the plan
//! without overshooting. This prints, for every norm and beta, the mean normalised cost (the
//! optimal trajectory scores 0, the straight line 1) after corrections 1 to 5, over both scenes,
//! both location models and five noise draws per model (0.03 rad per joint, the simulated
//! study's default), and marks the beta with the lowest mean over the five.
//!
//! `cargo run --release -p amend-sim --example study_beta [-- NORM...]`

use amend_sim::robot_world::RobotWorld;
use amend_sim::runner::Silent;
use amend_sim::sweep::World;
use amend_sim::{ExperimentConfig, Learning, Reference, SimulatedUser, UserModel, run};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const BETAS: [f64; 11] = [
    1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0, 2000.0,
];
const CORRECTIONS: usize = 5;
const DRAWS: u64 = 5;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let norms = if args.is_empty() {
        vec!["euclidean".to_string(), "velocity".to_string()]
    } else {
        args
    };
    let config = ExperimentConfig::default();
    let world = RobotWorld::new(&config)?;
    let scenes = world.study()?;
    let references: Vec<Reference> = scenes
        .iter()
        .map(|s| Reference::new(&s.task, &s.truth))
        .collect();
    println!(
        "waypoints {}, {} corrections, scenes {}, users largest + anywhere, noise 0.03 rad x {DRAWS} draws",
        config.waypoints,
        CORRECTIONS,
        scenes
            .iter()
            .map(|s| s.name.as_str())
            .collect::<Vec<_>>()
            .join(" + ")
    );
    for label in &norms {
        let norm: amend_core::Interpretation = label.parse()?;
        println!("\nnorm {label}: mean normalised cost after correction 1..{CORRECTIONS}");
        let mut best = (f64::INFINITY, 0.0);
        for beta in BETAS {
            let mut sums = [0.0; CORRECTIONS];
            let mut runs = 0;
            for (scene, reference) in scenes.iter().zip(&references) {
                for model in [UserModel::Largest, UserModel::Anywhere] {
                    for draw in 0..DRAWS {
                        let learning = Learning {
                            norm: norm.clone(),
                            candidates: Vec::new(),
                            learner: amend_core::LearnerSpec::Gradient,
                            beta,
                            user: SimulatedUser { model, noise: 0.03 },
                            iterations: CORRECTIONS,
                        };
                        let mut rng = ChaCha8Rng::seed_from_u64(draw);
                        let records =
                            run(&scene.task, reference, &learning, &mut rng, &mut Silent)?;
                        for (sum, record) in sums.iter_mut().zip(&records[1..]) {
                            *sum += record.normalized_cost;
                        }
                        runs += 1;
                    }
                }
            }
            let means: Vec<f64> = sums.iter().map(|s| s / runs as f64).collect();
            let overall = means.iter().sum::<f64>() / CORRECTIONS as f64;
            if overall < best.0 {
                best = (overall, beta);
            }
            println!(
                "  beta {beta:>6}: {}   mean {overall:.3}",
                means
                    .iter()
                    .map(|m| format!("{m:6.3}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            );
        }
        println!("  lowest mean: beta {}", best.1);
    }
    Ok(())
}
