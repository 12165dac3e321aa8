<?xml version="1.0"?>
<!-- Only the message definitions amend's ROS bridge uses; see crates/amend-ros/msg/README.md. -->
<package format="2">
  <name>trajectory_msgs</name>
  <version>0.0.0</version>
  <description>ROS 1 trajectory_msgs definitions used by amend</description>
  <maintainer email="amend@example.invalid">amend</maintainer>
  <license>BSD</license>
</package>
