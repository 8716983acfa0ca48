"""croprow_ros1: vision-based crop-row following (U-Net + triangle scan + ViSP servoing).

The algorithms in this package never import rospy; the ROS nodes in ``croprow_ros1.nodes``
are thin wrappers around them.
"""

__version__ = "0.1.0"

#: Side length of the square scan space: all image coordinates are in a 512x512 space
#: (docs/requirements.md "Algorithms").
SCAN_SIZE = 512
