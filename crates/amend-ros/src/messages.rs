//! The ROS 1 message types the bridge reads and writes, generated at build time from the
//! definitions in `msg/` (`std_msgs`, `sensor_msgs`, `trajectory_msgs`, `geometry_msgs`,
//! `nav_msgs`, and kinova-ros's `kinova_msgs`). A type's MD5 sum is computed from its
//! definition, as ROS computes it, so these types talk to roscpp and rospy nodes.
#![allow(
    missing_docs,
    clippy::all,
    non_snake_case,
    non_camel_case_types,
    unused
)]

include!(concat!(env!("OUT_DIR"), "/messages.rs"));
