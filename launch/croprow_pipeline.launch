<?xml version="1.0"?>
<!-- The whole crop-row pipeline:
       image -> segmentation (U-Net) -> crop_row_mask -> row_detector (triangle scan, EOR filter)
       -> crop_row (+ overlay) -> controller (ViSP IBVS or P law) -> cmd_vel_follow
       -> row_state_machine (FOLLOWING / EXITING / HALTED, watchdog) -> cmd_vel
     Husky with the stock RealSense driver, straight to the velocity controller:
       roslaunch croprow_ros1 croprow_pipeline.launch image:=/realsense/color/image_raw \
         camera_info:=/realsense/color/camera_info cmd_vel:=/husky_velocity_controller/cmd_vel
     (the default cmd_vel:=/cmd_vel feeds twist_mux, where the joystick keeps precedence). -->
<launch>
  <!-- namespace of the four nodes and of their relative topics (crop_row_mask, crop_row, overlay,
       cmd_vel_follow, row_state) -->
  <arg name="ns" default="/"/>
  <!-- colour camera (sensor_msgs/Image) and its sensor_msgs/CameraInfo -->
  <arg name="image" default="/camera/color/image_raw"/>
  <arg name="camera_info" default="/camera/color/camera_info"/>
  <!-- robot twist output: /cmd_vel (twist_mux input) or /husky_velocity_controller/cmd_vel -->
  <arg name="cmd_vel" default="/cmd_vel"/>
  <!-- wheel odometry (nav_msgs/Odometry) for the heading-hold exit and the exit's distance bound;
       Husky: /odometry/filtered or /husky_velocity_controller/odom. Without it the state machine
       runs the paper's exit, bounded by v*t. -->
  <arg name="odom" default="/odom"/>
  <!-- steering law: ibvs (ViSP visual servoing) or p (the paper's P law; plaw is read as p) -->
  <arg name="law" default="ibvs"/>
  <!-- segmentation model (.onnx for backend onnx, model.pt or a folder for torch) -->
  <arg name="model" default="$(find croprow_ros1)/models/unet16/model_int8.onnx"/>
  <arg name="backend" default="onnx"/>
  <!-- inference threads [threads] -->
  <arg name="threads" default="2"/>
  <!-- true: segmentation_node publishes crop_row_mask (rviz's Mask panel, other consumers) and
       row_detector scans it; false: row_detector runs the same U-Net in-process (one ROS hop and
       one mask conversion less: lower image -> cmd_vel latency, no crop_row_mask topic) -->
  <arg name="segmentation_node" default="true"/>
  <!-- image / mask queues [messages]: 1 keeps the newest frame; larger for lossless bag replay -->
  <arg name="queue_size" default="1"/>
  <!-- parameter files (every key documented in them) -->
  <arg name="segmentation_config" default="$(find croprow_ros1)/config/segmentation.yaml"/>
  <arg name="detector_config" default="$(find croprow_ros1)/config/row_detector.yaml"/>
  <arg name="controller_config" default="$(find croprow_ros1)/config/controller.yaml"/>
  <arg name="state_machine_config" default="$(find croprow_ros1)/config/row_state_machine.yaml"/>
  <arg name="output" default="screen"/>
  <!-- true: roslaunch restarts a node that dies (after respawn_delay [s]); while it is down the
       robot gets no cmd_vel and the Husky's velocity controller stops it after its 0.25 s command
       timeout (the last line of defence, docs/control.md). Ignored when required is true. -->
  <arg name="respawn" default="true"/>
  <arg name="respawn_delay" default="1.0"/>
  <!-- true: roslaunch stops everything when a node dies (the rostests use it to fail fast);
       overrides respawn -->
  <arg name="required" default="false"/>
  <arg name="_respawn" value="$(eval arg('respawn') and not arg('required'))"/>
  <!-- true: rviz with rviz/croprow.rviz in the namespace: the overlay on the camera frame, the
       mask, the camera and a 3D view of the row markers in base_link -->
  <arg name="rviz" default="false"/>
  <!-- true: rosbag record of the inputs and outputs (bag name prefix record_prefix, relative to
       ROS_HOME; compressed camera topics stay compressed) -->
  <arg name="record" default="false"/>
  <arg name="record_prefix" default="croprow"/>

  <group ns="$(arg ns)">
    <node if="$(arg segmentation_node)" pkg="croprow_ros1" type="segmentation_node"
          name="segmentation" output="$(arg output)" required="$(arg required)"
          respawn="$(arg _respawn)" respawn_delay="$(arg respawn_delay)">
      <rosparam command="load" file="$(arg segmentation_config)"/>
      <param name="model" value="$(arg model)"/>
      <param name="backend" value="$(arg backend)"/>
      <param name="threads" value="$(arg threads)"/>
      <param name="queue_size" value="$(arg queue_size)"/>
      <remap from="image" to="$(arg image)"/>
    </node>

    <node pkg="croprow_ros1" type="row_detector_node" name="row_detector" output="$(arg output)"
          required="$(arg required)"
          respawn="$(arg _respawn)" respawn_delay="$(arg respawn_delay)">
      <rosparam command="load" file="$(arg detector_config)"/>
      <param name="detector" value="$(eval 'mask' if arg('segmentation_node') else 'unet')"/>
      <param unless="$(arg segmentation_node)" name="model" value="$(arg model)"/>
      <param unless="$(arg segmentation_node)" name="backend" value="$(arg backend)"/>
      <param unless="$(arg segmentation_node)" name="threads" value="$(arg threads)"/>
      <param name="queue_size" value="$(arg queue_size)"/>
      <!-- detector unet: the camera; mask: the frames under the overlay (subscribed only while
           the overlay is watched) -->
      <remap from="image" to="$(arg image)"/>
    </node>

    <node pkg="croprow_ros1" type="controller_node" name="controller" output="$(arg output)"
          required="$(arg required)"
          respawn="$(arg _respawn)" respawn_delay="$(arg respawn_delay)">
      <rosparam command="load" file="$(arg controller_config)"/>
      <param name="law" value="$(arg law)"/>
      <remap from="camera_info" to="$(arg camera_info)"/>
    </node>

    <node pkg="croprow_ros1" type="row_state_machine_node" name="row_state_machine"
          output="$(arg output)" required="$(arg required)"
          respawn="$(arg _respawn)" respawn_delay="$(arg respawn_delay)">
      <rosparam command="load" file="$(arg state_machine_config)"/>
      <remap from="cmd_vel" to="$(arg cmd_vel)"/>
      <remap from="odom" to="$(arg odom)"/>
      <remap from="camera_info" to="$(arg camera_info)"/>
    </node>

    <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz"
          args="-d $(find croprow_ros1)/rviz/croprow.rviz">
      <!-- rviz shows raw images only (Debian has no compressed image_transport plugin): for a
           .../compressed camera its Camera panel shows the raw topic beside it, if published;
           the Overlay panel is the camera frame either way -->
      <remap from="image" to="$(eval arg('image')[:-len('/compressed')] if arg('image').endswith('/compressed') else arg('image'))"/>
    </node>

    <node if="$(arg record)" pkg="rosbag" type="record" name="record" output="$(arg output)"
          args="-o $(arg record_prefix) $(arg image) $(arg camera_info) crop_row_mask crop_row
                cmd_vel_follow row_state row_markers $(arg cmd_vel) /tf /tf_static /diagnostics"/>
  </group>
</launch>
