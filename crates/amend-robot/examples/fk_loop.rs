//! Times the tip pose plus its Jacobian on the JACO2 in short batches and prints the fastest
//! and the median batch, in ns per call: for comparing two builds of the kinematics on a
//! shared machine, where the fastest batch is the least disturbed (`amend bench kinematics`
//! is the benchmark of record). Also a loop for profilers. Usage:
//! cargo run --release -p amend-robot --example fk_loop -- [BATCHES]

use std::hint::black_box;
use std::time::Instant;

use amend_robot::Robot;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn main() {
    let batches: usize = std::env::args().nth(1).map_or(200, |s| s.parse().unwrap());
    let robot = Robot::jaco2();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let configurations: Vec<Vec<f64>> = (0..256)
        .map(|_| {
            (0..robot.dof())
                .map(|_| rng.random_range(-3.0..3.0))
                .collect()
        })
        .collect();
    let mut jacobian = robot.jacobian_buffer();
    let mut per_call = Vec::with_capacity(batches);
    for _ in 0..batches {
        let start = Instant::now();
        for q in &configurations {
            let tip = robot
                .tip_pose_and_jacobian(black_box(q), &mut jacobian)
                .unwrap();
            black_box((tip, &jacobian));
        }
        per_call.push(start.elapsed().as_secs_f64() * 1e9 / configurations.len() as f64);
    }
    per_call.sort_by(f64::total_cmp);
    println!(
        "fastest {:.1} ns, median {:.1} ns",
        per_call[0],
        per_call[per_call.len() / 2]
    );
}
