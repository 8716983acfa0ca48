<?xml version="1.0"?>
<!-- The closed loop in the field simulator: simulator_node (rendered camera, Husky unicycle,
     wheel odometry, /clock) -> croprow_pipeline.launch (segmentation -> row_detector ->
     controller -> row_state_machine) -> cmd_vel -> simulator_node. Everything runs on the
     simulator's clock (/use_sim_time).
       roslaunch croprow_ros1 sim.launch law:=p scenario:=/path/to/scenario.yaml rviz:=true -->
<launch>
  <!-- scenario YAML ('' = straight 6 m sugar-beet rows, the paper's setting) -->
  <arg name="scenario" default=""/>
  <arg name="seed" default="0"/>
  <!-- start offset from the row [m] and heading to it [deg] -->
  <arg name="start_lateral" default="0.0"/>
  <arg name="start_heading_deg" default="0.0"/>
  <!-- simulated seconds per wall second (lower it on a slow CPU) -->
  <arg name="real_time_factor" default="1.0"/>
  <!-- steering law: ibvs (ViSP) or p (the paper's P law) -->
  <arg name="law" default="ibvs"/>
  <arg name="model" default="$(find croprow_ros1)/models/unet16/model.onnx"/>
  <arg name="threads" default="2"/>
  <arg name="state_machine_config" default="$(find croprow_ros1)/config/row_state_machine.yaml"/>
  <arg name="rviz" default="false"/>
  <arg name="output" default="screen"/>
  <arg name="required" default="false"/>

  <param name="/use_sim_time" value="true"/>

  <node pkg="croprow_ros1" type="simulator_node" name="simulator" output="$(arg output)"
        required="$(arg required)">
    <rosparam command="load" file="$(find croprow_ros1)/config/simulator.yaml"/>
    <param name="scenario" value="$(arg scenario)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="start_lateral" value="$(arg start_lateral)"/>
    <param name="start_heading_deg" value="$(arg start_heading_deg)"/>
    <param name="real_time_factor" value="$(arg real_time_factor)"/>
    <remap from="image" to="/camera/color/image_raw"/>
    <remap from="camera_info" to="/camera/color/camera_info"/>
    <remap from="cmd_vel" to="/cmd_vel"/>
    <remap from="odom" to="/odom"/>
  </node>

  <include file="$(find croprow_ros1)/launch/croprow_pipeline.launch">
    <arg name="image" value="/camera/color/image_raw"/>
    <arg name="camera_info" value="/camera/color/camera_info"/>
    <arg name="cmd_vel" value="/cmd_vel"/>
    <arg name="odom" value="/odom"/>
    <arg name="law" value="$(arg law)"/>
    <arg name="model" value="$(arg model)"/>
    <arg name="threads" value="$(arg threads)"/>
    <arg name="state_machine_config" value="$(arg state_machine_config)"/>
    <arg name="output" value="$(arg output)"/>
    <arg name="required" value="$(arg required)"/>
  </include>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz"
        args="-d $(find croprow_ros1)/rviz/croprow.rviz"/>
</launch>
