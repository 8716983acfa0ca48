<?xml version="1.0"?>
<!-- The closed loop in the field simulator: simulator_node (rendered camera, Husky unicycle,
     wheel odometry, /clock) -> croprow_pipeline.launch (segmentation -> row_detector ->
     controller -> row_state_machine) -> cmd_vel -> simulator_node. Everything runs on the
     simulator's clock (/use_sim_time).
       roslaunch croprow_ros1 sim.launch law:=p scenario:=/path/to/scenario.yaml rviz:=true
     A whole field (the default scenario has 7 rows; start on the outer right one, 3 rows right
     of the central row, and serpentine left over 6 rows):
       roslaunch croprow_ros1 sim.launch field_rows:=6 start_lateral:=-1.5 -->
<launch>
  <!-- scenario YAML ('' = straight 6 m sugar-beet rows, the paper's setting) -->
  <arg name="scenario" default=""/>
  <arg name="seed" default="0"/>
  <!-- start offset from the row [m] and heading to it [deg] -->
  <arg name="start_lateral" default="0.0"/>
  <arg name="start_heading_deg" default="0.0"/>
  <!-- simulated seconds per wall second (lower it on a slow CPU) -->
  <arg name="real_time_factor" default="1.0"/>
  <!-- true: after each frame the simulator holds its clock until the row detector's crop_row of
       that frame arrives (simulator ~lockstep): the same closed loop at any CPU load (tests) -->
  <arg name="lockstep" default="false"/>
  <!-- steering law: ibvs (ViSP) or p (the paper's P law) -->
  <arg name="law" default="ibvs"/>
  <arg name="model" default="$(find croprow_ros1)/models/unet16/model_int8.onnx"/>
  <arg name="threads" default="2"/>
  <arg name="state_machine_config" default="$(find croprow_ros1)/config/row_state_machine.yaml"/>
  <!-- field plan of row_state_machine (its ~field_rows, ~row_step, ~row_spacing,
       ~headland_depth): rows to drive (1: one row, then HALTED), rows to the next row at the
       first turn (+ left), and the scenario's row spacing [m] and usable headland depth [m] -->
  <arg name="field_rows" default="1"/>
  <arg name="row_step" default="1"/>
  <arg name="row_spacing" default="0.5"/>
  <arg name="headland_depth" default="3.0"/>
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
    <param name="lockstep" value="$(arg lockstep)"/>
    <remap from="lockstep_row" to="/crop_row"/>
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
  <group ns="row_state_machine">
    <param name="field_rows" value="$(arg field_rows)"/>
    <param name="row_step" value="$(arg row_step)"/>
    <param name="row_spacing" value="$(arg row_spacing)"/>
    <param name="headland_depth" value="$(arg headland_depth)"/>
  </group>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz"
        args="-d $(find croprow_ros1)/rviz/croprow.rviz"/>
</launch>
