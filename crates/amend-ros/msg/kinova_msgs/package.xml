<?xml version="1.0"?>
<!-- Only the message definitions amend's ROS bridge uses; see crates/amend-ros/msg/README.md. -->
<package format="2">
  <name>kinova_msgs</name>
  <version>0.0.0</version>
  <description>kinova-ros kinova_msgs definitions used by amend</description>
  <maintainer email="amend@example.invalid">amend</maintainer>
  <license>BSD</license>
</package>
