//! Evaluates every feature with gradients many times, for profilers
//! (`valgrind --tool=callgrind`). Usage:
//! cargo run --release -p amend-robot --example features_loop -- [SCENE.toml] [WAYPOINTS] [CALLS]

use std::sync::Arc;

use amend_core::Trajectory;
use amend_robot::{FeatureSet, Robot, Scene};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).map_or("scenes/prior_art.toml", String::as_str);
    let n: usize = args.get(2).map_or(41, |s| s.parse().unwrap());
    let calls: usize = args.get(3).map_or(2000, |s| s.parse().unwrap());
    let robot = Arc::new(Robot::jaco2());
    let text = std::fs::read_to_string(path).unwrap();
    let scene = Scene::from_toml_str(&text, &robot).unwrap();
    let set = FeatureSet::from_scene(robot, &scene);
    let line = Trajectory::straight_line(scene.start(), scene.goal(), n).unwrap();
    // A bent path, so that the hinges and proximities are active somewhere.
    let xi: Vec<f64> = line
        .as_flat()
        .iter()
        .enumerate()
        .map(|(i, v)| v + 0.1 * ((i as f64) * 0.37).sin())
        .collect();
    let mut ws = set.workspace();
    let mut values = vec![0.0; set.len()];
    let mut gradients = vec![0.0; set.len() * xi.len()];
    let mut total = 0.0;
    for _ in 0..calls {
        set.values_and_gradients(&xi, &mut ws, &mut values, &mut gradients)
            .unwrap();
        total += gradients[7];
    }
    println!("{}", total / calls as f64);
}
