"""ROS 1 nodes: per node a ROS-free core class and a thin rospy wrapper around it, on the
croprow_ros1 library; the only package of croprow_ros1 that imports rospy."""
