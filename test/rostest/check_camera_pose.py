#!/usr/bin/env python3
"""rostest: the controller and the row state machine take the camera pose from tf when it
exists, else their parameters (the controller then broadcasts them as a static transform); the
simulator broadcasts its scenario's camera mounting."""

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


def lookup_mounting(frame, timeout=30.0):
    """CameraMounting and notes of the tf base_link -> ``frame`` (30 s: five nodes start at once,
    the simulator last; on a loaded 2-core machine it took over 10 s to broadcast)."""
    buf = tf2_ros.Buffer()
    tf2_ros.TransformListener(buf)
    tr = buf.lookup_transform('base_link', frame, rospy.Time(0),
                              rospy.Duration(timeout)).transform
    return mounting_from_transform(
        (tr.translation.x, tr.translation.y, tr.translation.z),
        (tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w))


class CameraPoseTest(unittest.TestCase):
    def test_pose_from_tf(self):
        used = wait_param('/controller_tf/camera_pose_used')
        self.assertEqual(used['source'], 'tf', used)
        self.assertAlmostEqual(used['height'], 0.8, places=4)
        self.assertAlmostEqual(used['tilt_deg'], 30.0, places=3)
        self.assertAlmostEqual(used['forward'], 0.25, places=4)

    def test_state_machine_pose_from_tf(self):
        used = wait_param('/row_state_machine_tf/camera_pose_used')
        self.assertEqual(used['source'], 'tf', used)
        self.assertAlmostEqual(used['height'], 0.8, places=4)
        self.assertAlmostEqual(used['tilt_deg'], 30.0, places=3)
        self.assertAlmostEqual(used['forward'], 0.25, places=4)

    def test_simulator_broadcasts_the_scenario_camera(self):
        mount, notes = lookup_mounting('sim_camera_optical_frame')
        self.assertEqual(notes, [])
        self.assertAlmostEqual(mount.height, 0.8, places=6)
        self.assertAlmostEqual(math.degrees(mount.tilt), 42.0, places=4)
        self.assertAlmostEqual(mount.forward, 0.5, places=6)

    def test_params_fallback_broadcast_as_static_tf(self):
        used = wait_param('/controller_params/camera_pose_used')
        self.assertEqual(used['source'], 'params', used)
        self.assertEqual((used['height'], used['forward']), (1.1, 0.5))
        self.assertAlmostEqual(used['tilt_deg'], 40.0, places=6)
        mount, notes = lookup_mounting('unmounted_camera_optical_frame')
        self.assertEqual(notes, [])
        self.assertAlmostEqual(mount.height, 1.1, places=6)
        self.assertAlmostEqual(math.degrees(mount.tilt), 40.0, places=4)


if __name__ == '__main__':
    rospy.init_node('check_camera_pose')
    rostest.rosrun('croprow_ros1', 'camera_pose', CameraPoseTest)
