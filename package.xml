<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>croprow_ros1</name>
  <version>0.1.0</version>
  <description>
    Vision-based crop-row following for ROS 1 Noetic: U-Net crop-row segmentation, the
    triangle scan and end-of-row detection of de Silva, Cielniak and Gao (2024), an excess-green
    baseline, ViSP visual-servoing and P-law controllers, and a row-end state machine.
  </description>
  <maintainer email="croprow@example.com">croprow_ros1 team</maintainer>
  <license>BSD-3-Clause</license>

  <!-- Every key resolves with rosdep install (from-paths ., ignore-src) on Ubuntu 20.04 +
       ROS Noetic. Debian 12 ships ROS 1 itself (no ros.org apt repository): the same keys
       name its packages there, tools/bootstrap.sh installs them with apt (README "Ubuntu
       Noetic and Debian 12"). -->
  <buildtool_depend>catkin</buildtool_depend>

  <build_depend>message_generation</build_depend>
  <!-- ViSP (the IBVS C++ module): the ROS package `visp` on Noetic (ros-noetic-visp),
       Debian's libvisp-dev on Debian 12 -->
  <build_depend>visp</build_depend>
  <build_depend>pybind11-dev</build_depend>

  <depend>std_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>geometry_msgs</depend>
  <!-- live tuning (generate_dynamic_reconfigure_options, the Python server); Debian 12:
       python3-dynamic-reconfigure + libdynamic-reconfigure-config-init-mutex-dev -->
  <depend>dynamic_reconfigure</depend>
  <!-- /diagnostics status of every node -->
  <exec_depend>diagnostic_updater</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>

  <exec_depend>message_runtime</exec_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>python3-rospkg</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rviz</exec_depend>
  <exec_depend>visp</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-onnxruntime-pip</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- camera pose from tf, its static transform, the row markers, rviz:=true, record:=true -->
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rosbag</exec_depend>

  <test_depend>rostest</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <!-- rosbags (writes the bags of croprow replay / bench and of the rostests) has no rosdep key:
       pip install -r requirements.txt -->

  <export>
  </export>
</package>
