//! Generates the ROS message types from the definitions in `msg/` (one folder per ROS package,
//! as catkin lays them out) into `$OUT_DIR/messages.rs`, which `src/messages.rs` includes.

use std::path::PathBuf;

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    let msg = root.join("msg");
    println!("cargo:rerun-if-changed={}", msg.display());
    let (tokens, files) =
        roslibrust_codegen::find_and_generate_ros_messages_without_ros_package_path(vec![msg])
            .unwrap_or_else(|e| panic!("cannot generate the ROS message types from msg/: {e}"));
    for file in files {
        println!("cargo:rerun-if-changed={}", file.display());
    }
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets it")).join("messages.rs");
    std::fs::write(&out, tokens.to_string())
        .unwrap_or_else(|e| panic!("cannot write {}: {e}", out.display()));
}
