<?xml version="1.0"?>
<!-- Row detector: camera image (or crop-row mask) -> crop_row (croprow_ros1/CropRow) + overlay.
     roslaunch croprow_ros1 row_detector.launch image:=/realsense/color/image_raw -->
<launch>
  <!-- namespace of the node and of its relative topics crop_row, overlay, crop_row_mask -->
  <arg name="ns" default="/"/>
  <!-- colour camera topic (sensor_msgs/Image), remapped onto the node's relative `image` -->
  <arg name="image" default="/camera/color/image_raw"/>
  <!-- crop-row mask topic (mono8) used when detector:=mask -->
  <arg name="mask" default="crop_row_mask"/>
  <!-- exg (excess-green baseline on the image), unet (U-Net in-process + triangle scan on the
       image) or mask (triangle scan on the mask of segmentation_node) -->
  <arg name="detector" default="exg"/>
  <!-- unet: model file (.onnx) or folder; "" = the shipped models/unet16/model_int8.onnx -->
  <arg name="model" default=""/>
  <!-- parameter file; every key is documented in it -->
  <arg name="config" default="$(find croprow_ros1)/config/row_detector.yaml"/>
  <!-- input queue [messages]: 1 keeps the newest frame; larger for lossless bag replay -->
  <arg name="queue_size" default="1"/>
  <arg name="output" default="screen"/>
  <!-- true: roslaunch restarts the node when it dies, after respawn_delay [s] -->
  <arg name="respawn" default="true"/>
  <arg name="respawn_delay" default="1.0"/>

  <group ns="$(arg ns)">
    <node pkg="croprow_ros1" type="row_detector_node" name="row_detector" output="$(arg output)"
          respawn="$(arg respawn)" respawn_delay="$(arg respawn_delay)">
      <rosparam command="load" file="$(arg config)"/>
      <param name="detector" value="$(arg detector)"/>
      <param name="model" value="$(arg model)"/>
      <param name="queue_size" value="$(arg queue_size)"/>
      <remap from="image" to="$(arg image)"/>
      <remap from="crop_row_mask" to="$(arg mask)"/>
    </node>
  </group>
</launch>
