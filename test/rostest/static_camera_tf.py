#!/usr/bin/env python3
"""rostest helper: broadcast base_link -> ~frame as a static transform of a camera mounting
(~height [m], ~tilt_deg [deg], ~forward [m]), as robot_state_publisher would from a URDF."""

import math

import rospy
import tf2_ros
from geometry_msgs.msg import TransformStamped

from croprow_ros1.control import CameraMounting
from croprow_ros1.control.ground import mounting_to_transform

rospy.init_node('static_camera_tf')
mount = CameraMounting(height=rospy.get_param('~height'),
                       tilt=math.radians(rospy.get_param('~tilt_deg')),
                       forward=rospy.get_param('~forward'))
(x, y, z), (qx, qy, qz, qw) = mounting_to_transform(mount)
t = TransformStamped()
t.header.stamp = rospy.Time.now()
t.header.frame_id = rospy.get_param('~base_frame', 'base_link')
t.child_frame_id = rospy.get_param('~frame')
t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = x, y, z
t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z = qx, qy, qz
t.transform.rotation.w = qw
broadcaster = tf2_ros.StaticTransformBroadcaster()
broadcaster.sendTransform(t)
rospy.spin()
