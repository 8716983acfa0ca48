#!/usr/bin/env python3
"""rostest: the controller takes the camera pose from tf when it exists, else its parameters
(and then broadcasts them as a static transform)."""

import math
import unittest

import rospy
import rostest
import tf2_ros

from croprow_ros1.control.ground import mounting_from_transform


def wait_param(name, timeout=30.0):
    deadline = rospy.get_time() + timeout
    while rospy.get_time() < deadline and not rospy.is_shutdown():
        if rospy.has_param(name):
            return rospy.get_param(name)
        rospy.sleep(0.1)
    raise AssertionError(f'{name} not set within {timeout} s')


class CameraPoseTest(unittest.TestCase):
    def test_pose_from_tf(self):
        used = wait_param('/controller_tf/camera_pose_used')
        self.assertEqual(used['source'], 'tf', used)
        self.assertAlmostEqual(used['height'], 0.8, places=4)
        self.assertAlmostEqual(used['tilt_deg'], 30.0, places=3)
        self.assertAlmostEqual(used['forward'], 0.25, places=4)

    def test_params_fallback_broadcast_as_static_tf(self):
        used = wait_param('/controller_params/camera_pose_used')
        self.assertEqual(used['source'], 'params', used)
        self.assertEqual((used['height'], used['forward']), (1.1, 0.5))
        self.assertAlmostEqual(used['tilt_deg'], 40.0, places=6)
        buf = tf2_ros.Buffer()
        tf2_ros.TransformListener(buf)
        tr = buf.lookup_transform('base_link', 'unmounted_camera_optical_frame', rospy.Time(0),
                                  rospy.Duration(10.0)).transform
        mount, notes = mounting_from_transform(
            (tr.translation.x, tr.translation.y, tr.translation.z),
            (tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w))
        self.assertEqual(notes, [])
        self.assertAlmostEqual(mount.height, 1.1, places=6)
        self.assertAlmostEqual(math.degrees(mount.tilt), 40.0, places=4)


if __name__ == '__main__':
    rospy.init_node('check_camera_pose')
    rostest.rosrun('croprow_ros1', 'camera_pose', CameraPoseTest)
