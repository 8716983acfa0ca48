"""Controller node: croprow_ros1/CropRow -> follow twist (ViSP IBVS or the paper's P law).

Subscribes ``crop_row`` (croprow_ros1/CropRow) and ``camera_info`` (sensor_msgs/CameraInfo; its
intrinsics are scaled to the 512 x 512 scan space), publishes ``cmd_vel_follow``
(geometry_msgs/Twist) for each CropRow. The laws live in ``croprow_ros1.control``
(``IbvsController`` on the C++ module ``croprow_visp_servo``, ``PaperPController``); this module
only converts messages. Every published twist is finite and within ``~max_v``/``~max_omega``.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

from croprow_ros1.nodes import _params

LAWS = ('ibvs', 'p')


@dataclass(frozen=True)
class ControllerParams:
    """Private (~) parameters of controller_node. Units in brackets."""

    law: str = 'ibvs'               # 'ibvs' (ViSP visual servoing) or 'p' (the paper's P law)
    v: float = 0.5                  # constant forward speed [m/s], [0, max_v]
    max_v: float = 1.0              # |v| limit [m/s], (0, 1.0] (Husky cap)
    max_omega: float = 2.0          # |omega| limit [rad/s], (0, 2.0] (Husky cap)
    p_alpha: float = -1.6           # P law gain alpha [rad/s], < 0 (REP-103: row right -> turn right)
    p_w_theta: float = 1.0          # P law weight of the heading error [1/rad], >= 0
    p_w_offset: float = 1.0 / 256   # P law weight of the lateral offset [1/px], >= 0
    ibvs_gain: float = 2.0          # IBVS feature convergence rate lambda [1/s], (0, 20]
    ibvs_w_x: float = 1.0           # IBVS weight of the lateral feature X [-], >= 0
    ibvs_w_theta: float = 0.1       # IBVS weight of the line-angle feature [-], >= 0
    ibvs_y_ref: float = 511.0       # IBVS scan-space row of the X feature [px], [0, 2048]
    camera_height: float = 1.0      # optical centre above the ground [m], [0.1, 5]
    camera_tilt_deg: float = 35.0   # camera pitch below the horizontal [deg], (0, 90)
    camera_forward: float = 0.4     # camera ahead of base_link [m], [-2, 2]
    wait_for_camera_info: bool = True  # ibvs: publish nothing until the first camera_info
    publish_on_invalid: bool = False   # publish a zero twist for an invalid row (else nothing:
    #                                    the state machine holds the last twist, then stops)
    queue_size: int = 1             # crop_row queue [messages], >= 1
    warn_period: float = 5.0        # minimum period of repeated warnings [s], > 0
    input_timeout: float = 5.0      # ibvs: warn, naming the topic, while no camera_info [s], > 0

    def __post_init__(self):
        _params.require(self.law in LAWS, f"~law must be one of {LAWS}, got {self.law!r}")
        _params.require(self.queue_size >= 1, f"~queue_size must be >= 1, got {self.queue_size}")
        _params.in_range('warn_period', self.warn_period, 0.0, lo_open=True)
        _params.in_range('input_timeout', self.input_timeout, 0.0, lo_open=True)
        _params.in_range('camera_tilt_deg', self.camera_tilt_deg, 0.0, 90.0, lo_open=True,
                         hi_open=True)
        # The library dataclasses check the rest (both laws); their messages name the field.
        try:
            self.law_params('p')
            self.law_params('ibvs')
        except ValueError as exc:
            raise ValueError(f"~{self._prefix(exc)}: {exc}") from None

    @staticmethod
    def _prefix(exc: Exception) -> str:
        """The node parameter that a library field's message is about."""
        name = str(exc).split(' ', 1)[0]
        table = {'max_v': 'max_v', 'max_omega': 'max_omega', 'v': 'v', 'alpha': 'p_alpha',
                 'w_theta': 'p_w_theta/ibvs_w_theta', 'w_offset': 'p_w_offset',
                 'gain': 'ibvs_gain', 'w_x': 'ibvs_w_x', 'y_ref': 'ibvs_y_ref',
                 'height': 'camera_height', 'tilt': 'camera_tilt_deg',
                 'forward': 'camera_forward'}
        return table.get(name, name)

    def limits(self):
        from croprow_ros1.control import RobotLimits

        return RobotLimits(max_v=self.max_v, max_omega=self.max_omega)

    def law_params(self, law: str | None = None):
        """PLawParams or IbvsParams of ``law`` (default ~law); the IBVS camera is the nominal
        D435i until a camera_info arrives."""
        from croprow_ros1.control import CameraMounting, IbvsParams, PLawParams

        limits = self.limits()
        if (law or self.law) == 'p':
            return PLawParams(v=self.v, alpha=self.p_alpha, w_theta=self.p_w_theta,
                              w_offset=self.p_w_offset, limits=limits)
        mounting = CameraMounting(height=self.camera_height,
                                  tilt=math.radians(self.camera_tilt_deg),
                                  forward=self.camera_forward)
        return IbvsParams(v=self.v, gain=self.ibvs_gain, w_x=self.ibvs_w_x,
                          w_theta=self.ibvs_w_theta, y_ref=self.ibvs_y_ref, mounting=mounting,
                          limits=limits)

    @classmethod
    def from_dict(cls, values: dict) -> ControllerParams:
        return _params.from_dict(cls, values)


class RowController:
    """ROS-free core: CropRow/RowDetection -> Twist (or None: publish nothing)."""

    def __init__(self, params: ControllerParams):
        from croprow_ros1.control import IbvsController, PaperPController

        self.params = params
        law = params.law_params()
        self.controller = PaperPController(law) if params.law == 'p' else IbvsController(law)
        self.camera = None           # scan-space CameraIntrinsics of the last camera_info
        self.last_problem = ''       # why the last compute returned None or a zero twist
        self._lock = threading.Lock()

    @property
    def needs_camera_info(self) -> bool:
        return self.params.law == 'ibvs'

    def set_camera_info(self, k, width: int, height: int) -> bool:
        """New camera intrinsics (row-major K, image size); True when they changed.

        Raises ValueError for an unusable camera_info (the previous intrinsics stay)."""
        from croprow_ros1.control import CameraIntrinsics

        cam = CameraIntrinsics.from_camera_info(list(k), int(width), int(height))
        with self._lock:
            changed = cam != self.camera
            if changed and self.needs_camera_info:
                self.controller.set_camera(cam)  # may raise ValueError: keep the old one
            self.camera = cam
        return changed

    def compute(self, det):
        """Twist for a RowDetection, or None when nothing should be published."""
        from croprow_ros1.control import ZERO

        self.last_problem = ''
        if det is None or not det.valid:
            self.last_problem = 'invalid row'
            return ZERO if self.params.publish_on_invalid else None
        if self.needs_camera_info and self.params.wait_for_camera_info and self.camera is None:
            self.last_problem = 'no camera_info yet'
            return None
        with self._lock:
            try:
                twist = self.controller.compute(det)
            except Exception as exc:  # never let a controller failure reach the wheels
                self.last_problem = f'{type(exc).__name__}: {exc}'
                return ZERO
        diag = getattr(self.controller, 'diagnostics', None)
        if isinstance(diag, dict) and diag and not diag.get('valid', True):
            self.last_problem = str(diag.get('reason', 'degenerate row'))
            if not self.params.publish_on_invalid:
                return None
        return twist


def twist_to_msg(twist):
    from geometry_msgs.msg import Twist

    msg = Twist()
    msg.linear.x = float(twist.v)
    msg.angular.z = float(twist.omega)
    return msg


class ControllerNode:
    """The rospy driver: parameters, subscribers, publisher."""

    def __init__(self):
        import rospy
        from geometry_msgs.msg import Twist
        from sensor_msgs.msg import CameraInfo

        from croprow_ros1.msg import CropRow

        self._rospy = rospy
        self.params = _params.load(ControllerParams, rospy, 'controller')
        self.core = RowController(self.params)
        self.pub = rospy.Publisher('cmd_vel_follow', Twist, queue_size=10)
        self.info_sub = rospy.Subscriber('camera_info', CameraInfo, self.on_camera_info,
                                         queue_size=1)
        self.row_sub = rospy.Subscriber('crop_row', CropRow, self.on_row,
                                        queue_size=self.params.queue_size)
        self.info_watchdog = None
        if self.core.needs_camera_info:
            from croprow_ros1.nodes.image_input import InputWatchdog

            self.info_watchdog = InputWatchdog(rospy, 'controller', 'camera_info',
                                               rospy.resolve_name('camera_info'),
                                               self.params.input_timeout,
                                               types=('sensor_msgs/CameraInfo',))
        rospy.loginfo('controller: law=%s v=%.2f m/s, %s%s -> %s', self.params.law, self.params.v,
                      rospy.resolve_name('crop_row'),
                      f" + {rospy.resolve_name('camera_info')}" if self.core.needs_camera_info
                      else '', rospy.resolve_name('cmd_vel_follow'))

    def on_camera_info(self, msg):
        if self.info_watchdog is not None:
            self.info_watchdog.tick()
        try:
            if self.core.set_camera_info(msg.K, msg.width, msg.height):
                cam = self.core.camera
                self._rospy.loginfo('controller: camera_info %dx%d -> scan-space fx=%.1f '
                                    'fy=%.1f cx=%.1f cy=%.1f px', msg.width, msg.height, cam.fx,
                                    cam.fy, cam.cx, cam.cy)
        except Exception as exc:
            self._rospy.logwarn_throttle(self.params.warn_period,
                                         'controller: unusable camera_info ignored (%s)', exc)

    def on_row(self, msg):
        from croprow_ros1.nodes.ros_image import msg_to_detection

        rospy = self._rospy
        try:
            det = msg_to_detection(msg)
        except Exception as exc:
            rospy.logwarn_throttle(self.params.warn_period, 'controller: bad CropRow (%s)', exc)
            det = None
        twist = self.core.compute(det)
        problem = self.core.last_problem
        if problem and problem != 'invalid row':
            rospy.logwarn_throttle(self.params.warn_period, 'controller: %s', problem)
        if twist is not None:
            self.pub.publish(twist_to_msg(twist))


def main(argv=None):
    _params.run_node('controller', ControllerNode, argv)


__all__ = ['ControllerNode', 'ControllerParams', 'RowController', 'main', 'twist_to_msg']
