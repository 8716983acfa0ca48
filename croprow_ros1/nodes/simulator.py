"""Field simulator node: the rendered camera, the robot and the simulated clock.

Subscribes ``cmd_vel`` (geometry_msgs/Twist). Publishes ``/clock`` (rosgraph_msgs/Clock: run
the other nodes with /use_sim_time), ``image`` (sensor_msgs/Image bgr8) and ``camera_info``
(sensor_msgs/CameraInfo) at the scenario's camera rate, ``odom`` (nav_msgs/Odometry: wheel
odometry with drift), ``true_row`` (croprow_ros1/CropRow: the true central row in scan space)
and ``true_offsets`` (geometry_msgs/Vector3Stamped: x = distance along the central row [m],
y = lateral offset from the nearest row line [m], z = heading to the row [rad]).
The simulation is ``croprow_ros1.sim`` (field, renderer, robot); this module only converts
messages and keeps the pace (``~real_time_factor``). Like the Husky's velocity controller, the
robot stops when no cmd_vel arrived for ``~cmd_timeout`` seconds of simulated time. Like a
robot's URDF, it broadcasts the scenario's camera mounting as the static transform
``~base_frame`` -> ``~frame_id`` (``~publish_camera_tf``), so that the pipeline's nodes take
the camera pose from tf (their ``~camera_pose`` auto) whatever the scenario's camera.
With ``~lockstep`` (the rostests) it also subscribes ``lockstep_row`` (croprow_ros1/CropRow, the
row detector's ``crop_row``) and, after each frame, holds the clock until the row of that frame
arrives (at most ``~lockstep_timeout`` wall seconds): a loaded CPU then slows the simulation down
instead of starving the pipeline, and the closed loop sees the same frames whatever the load.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import TransformStamped, Twist, Vector3Stamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image

from croprow_ros1.control import ground as G
from croprow_ros1.msg import CropRow
from croprow_ros1.nodes import _params
from croprow_ros1.nodes.ros_image import detection_to_msg, numpy_to_image
from croprow_ros1.params import param
from croprow_ros1.perception.detection import RowDetection
from croprow_ros1.sim.field import Field
from croprow_ros1.sim.loop import row_line_offsets
from croprow_ros1.sim.render import Camera, Renderer
from croprow_ros1.sim.robot import Robot
from croprow_ros1.sim.scenario import load_scenario


@dataclass(frozen=True)
class SimulatorParams:
    """Private (~) parameters of simulator_node (the field, camera and robot: the scenario)."""

    scenario: str = param('', "scenario YAML ('' = straight 6 m sugar-beet rows, the paper's)",
                          'path')
    seed: int = param(0, 'field and noise seed', '-', lo=0)
    start_lateral: float = param(0.0, 'start offset from the central row (left +)', 'm',
                                 lo=-2.0, hi=2.0)
    start_heading_deg: float = param(0.0, 'start heading to the row (left +)', 'deg',
                                     lo=-60.0, hi=60.0)
    real_time_factor: float = param(1.0, 'simulated seconds per wall second', '-', lo=0.0,
                                    hi=10.0, lo_open=True)
    clock_rate: float = param(100.0, '/clock, odom and physics step rate', 'Hz', lo=20.0,
                              hi=1000.0)
    cmd_timeout: float = param(0.25, 'no cmd_vel for longer (simulated time): the robot stops, '
                               'as husky_velocity_controller', 's', lo=0.0, hi=5.0, lo_open=True)
    frame_id: str = param('camera_color_optical_frame', 'image and camera_info frame', '-')
    odom_frame: str = param('odom', 'odometry frame', '-')
    base_frame: str = param('base_link', 'robot frame (odometry child frame)', '-')
    publish_camera_tf: bool = param(True, 'broadcast the scenario camera mounting as the static '
                                          'transform base_frame -> frame_id (a URDF\'s part)')
    lockstep: bool = param(False, 'after each frame hold the clock until the pipeline\'s row of '
                                  'that frame arrives on lockstep_row (tests: the same closed '
                                  'loop at any CPU load; off: real-time pacing only)')
    lockstep_timeout: float = param(2.0, 'longest wall-clock wait for the lockstep row; then the '
                                    'simulation goes on (and warns)', 's', lo=0.0, hi=60.0,
                                    lo_open=True)

    def __post_init__(self):
        _params.validate(self)

    @classmethod
    def from_dict(cls, values: dict) -> SimulatorParams:
        return _params.from_dict(cls, values)


class SimulatorCore:
    """ROS-free core: the world stepped in simulated time, frames and ground truth out."""

    def __init__(self, params: SimulatorParams):
        self.params = params
        self.scenario = load_scenario(params.scenario or None)
        self.field = Field(self.scenario.field, seed=params.seed)
        self.camera = Camera(self.scenario.camera)
        self.renderer = Renderer(self.field, self.camera, seed=params.seed)
        pose = self.field.start_pose(params.start_lateral, math.radians(params.start_heading_deg),
                                     self.scenario.start.along)
        self.robot = Robot(pose, self.scenario.robot, seed=params.seed)
        self.t = 0.0
        self._last_cmd = -math.inf
        self._lock = threading.Lock()
        self.frame_period = 1.0 / self.scenario.camera.rate_hz
        self._next_frame = 0.0

    def on_cmd(self, v: float, omega: float) -> None:
        with self._lock:
            self.robot.command(v, omega, self.t)
            self._last_cmd = self.t

    def step(self, dt: float) -> bool:
        """Advance by ``dt``; True when a camera frame is due."""
        with self._lock:
            if self.t - self._last_cmd > self.params.cmd_timeout and not self.robot.stopped:
                self.robot.command(0.0, 0.0, self.t - self.robot.cfg.latency)
                self._last_cmd = self.t
            self.robot.step(dt)
            self.t += dt
            due = self.t >= self._next_frame - 1e-9
            if due:
                self._next_frame += self.frame_period
            return due

    def frame(self):
        """(bgr image, true row or None, (s, lateral, heading)) at the current pose."""
        with self._lock:
            pose = self.robot.pose
        img = self.renderer.render(pose)
        gt = self.renderer.true_row(pose)
        s, lat, head = row_line_offsets(self.field, pose)
        lat -= float(self.field.offsets[int(np.argmin(np.abs(self.field.offsets - lat)))])
        return img, gt, (s, lat, head)


class Lockstep:
    """The clock's hold after a frame: released by the pipeline's row of that frame (its header
    stamp at or after the frame's) or, failing that, by a wall-clock timeout."""

    def __init__(self, timeout: float):
        self.timeout = timeout
        self.timeouts = 0
        self._cond = threading.Condition()
        self._waiting_for: float | None = None

    def frame_sent(self, stamp: float) -> None:
        with self._cond:
            self._waiting_for = stamp

    def row_received(self, stamp: float) -> None:
        with self._cond:
            if self._waiting_for is not None and stamp >= self._waiting_for - 1e-6:
                self._waiting_for = None
                self._cond.notify_all()

    def wait(self) -> bool:
        """Block until the awaited row arrived (True) or the timeout passed (False)."""
        with self._cond:
            released = self._cond.wait_for(lambda: self._waiting_for is None, self.timeout)
            if not released:
                self.timeouts += 1
                self._waiting_for = None
            return released


def true_row_msg(gt, header):
    """CropRow of the true central row (invalid when none is in view)."""
    if gt is None:
        det = RowDetection.invalid()
    else:
        det = RowDetection.from_points(gt.top_x, 0.0, gt.bottom_x, float(gt.height - 1),
                                       confidence=1.0)
    return detection_to_msg(det, header)


class SimulatorNode:
    """The rospy driver: parameters, cmd_vel in, the paced clock, frames and odometry out."""

    def __init__(self):
        self.params = _params.load(SimulatorParams, 'simulator')
        self.core = SimulatorCore(self.params)
        self.clock_pub = rospy.Publisher('/clock', Clock, queue_size=10)
        self.image_pub = rospy.Publisher('image', Image, queue_size=2)
        self.info_pub = rospy.Publisher('camera_info', CameraInfo, queue_size=2)
        self.odom_pub = rospy.Publisher('odom', Odometry, queue_size=10)
        self.row_pub = rospy.Publisher('true_row', CropRow, queue_size=2)
        self.offsets_pub = rospy.Publisher('true_offsets', Vector3Stamped, queue_size=10)
        self.cmd_sub = rospy.Subscriber('cmd_vel', Twist, self.on_cmd, queue_size=10)
        self._static_tf = self._broadcast_camera() if self.params.publish_camera_tf else None
        self.lockstep = Lockstep(self.params.lockstep_timeout) if self.params.lockstep else None
        if self.lockstep is not None:
            self.lockstep_sub = rospy.Subscriber(
                'lockstep_row', CropRow,
                lambda msg: self.lockstep.row_received(msg.header.stamp.to_sec()), queue_size=10)
        sc = self.core.scenario
        rospy.loginfo('simulator: scenario %s (%s, %d rows, %.1f m), camera %dx%d at %.0f Hz, '
                      'real-time factor %.2f%s', sc.name, sc.field.crop, sc.field.rows,
                      sc.field.row_length, sc.camera.width, sc.camera.height, sc.camera.rate_hz,
                      self.params.real_time_factor,
                      ', lockstep on lockstep_row' if self.lockstep is not None else '')

    def _broadcast_camera(self):
        """The camera's static transform base_frame -> frame_id (the scenario's mounting)."""
        (x, y, z), (qx, qy, qz, qw) = G.mounting_to_transform(self.core.camera.mounting)
        t = TransformStamped()
        t.header.stamp = self._stamp()
        t.header.frame_id, t.child_frame_id = self.params.base_frame, self.params.frame_id
        t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = x, y, z
        t.transform.rotation.x, t.transform.rotation.y = qx, qy
        t.transform.rotation.z, t.transform.rotation.w = qz, qw
        broadcaster = tf2_ros.StaticTransformBroadcaster()
        broadcaster.sendTransform(t)
        return broadcaster

    def on_cmd(self, msg: Twist):
        try:
            v, omega = float(msg.linear.x), float(msg.angular.z)
        except (AttributeError, TypeError, ValueError):
            v = omega = math.nan
        self.core.on_cmd(v, omega)

    def _stamp(self):
        return rospy.Time.from_sec(self.core.t)

    def run(self):
        core = self.core
        dt = 1.0 / self.params.clock_rate
        wall0, sim0 = time.monotonic(), core.t
        self.clock_pub.publish(Clock(clock=self._stamp()))
        while not rospy.is_shutdown():
            due = core.step(dt)
            self.clock_pub.publish(Clock(clock=self._stamp()))
            if due:
                self._publish_frame()
            self._publish_odom()
            if due and self.lockstep is not None:
                if not self.lockstep.wait():
                    rospy.logwarn_throttle(10.0, 'simulator: no row of the frame at %.2f s '
                                           'within %.1f s (%d frames so far): going on',
                                           core.t, self.lockstep.timeout,
                                           self.lockstep.timeouts)
                wall0, sim0 = time.monotonic(), core.t  # pace from here, no catching up
            ahead = (core.t - sim0) / self.params.real_time_factor - (time.monotonic() - wall0)
            if ahead > 0:
                time.sleep(ahead)

    def _publish_frame(self):
        img, gt, (s, lat, head) = self.core.frame()
        stamp = self._stamp()
        msg = numpy_to_image(img, 'bgr8')
        msg.header.stamp, msg.header.frame_id = stamp, self.params.frame_id
        cfg = self.core.camera.cfg
        info = CameraInfo()
        info.header = msg.header
        info.width, info.height = cfg.width, cfg.height
        info.distortion_model = 'plumb_bob'
        info.D = [0.0] * 5
        info.K = cfg.k_matrix()
        info.R = [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0]
        info.P = [cfg.fx, 0.0, cfg.cx, 0.0, 0.0, cfg.fy, cfg.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
        if self.lockstep is not None:
            self.lockstep.frame_sent(stamp.to_sec())
        self.image_pub.publish(msg)
        self.info_pub.publish(info)
        self.row_pub.publish(true_row_msg(gt, msg.header))
        off = Vector3Stamped()
        off.header.stamp, off.header.frame_id = stamp, self.params.base_frame
        off.vector.x, off.vector.y, off.vector.z = s, lat, head
        self.offsets_pub.publish(off)

    def _publish_odom(self):
        x, y, yaw = self.core.robot.odom
        o = Odometry()
        o.header.stamp, o.header.frame_id = self._stamp(), self.params.odom_frame
        o.child_frame_id = self.params.base_frame
        o.pose.pose.position.x, o.pose.pose.position.y = x, y
        o.pose.pose.orientation.z, o.pose.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        o.twist.twist.linear.x = self.core.robot.v
        o.twist.twist.angular.z = self.core.robot.omega
        self.odom_pub.publish(o)


def main(argv=None):
    rospy.init_node('simulator', argv=argv)
    try:
        node = SimulatorNode()
    except (ValueError, ImportError, OSError) as exc:
        rospy.logfatal('simulator: %s', exc)
        raise SystemExit(1) from None
    node.run()


__all__ = ['Lockstep', 'SimulatorCore', 'SimulatorNode', 'SimulatorParams', 'main', 'true_row_msg']
