"""ROS 1 nodes: thin rospy drivers around the croprow_ros1 library (nmea_navsat_driver style)."""
