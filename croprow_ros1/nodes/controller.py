"""Controller node: croprow_ros1/CropRow -> follow twist (ViSP IBVS or the paper's P law).

Subscribes ``crop_row`` (croprow_ros1/CropRow) and ``camera_info`` (sensor_msgs/CameraInfo; its
intrinsics are scaled to the 512 x 512 scan space), publishes ``cmd_vel_follow``
(geometry_msgs/Twist) for each CropRow. The laws live in ``croprow_ros1.control``
(``IbvsController`` on the C++ module ``croprow_visp_servo``, ``PaperPController``); this module
only converts messages. Every published twist is finite and within ``~max_v``/``~max_omega``.
"""

from __future__ import annotations

import dataclasses
import math
import threading
from dataclasses import dataclass

import rospy
from dynamic_reconfigure.msg import Config as ReconfigureConfig
from geometry_msgs.msg import Twist
from sensor_msgs.msg import CameraInfo
from visualization_msgs.msg import MarkerArray

from croprow_ros1.cfg import ControllerConfig
from croprow_ros1.control import (
    LAW_ALIASES,
    LAWS,
    ZERO,
    CameraIntrinsics,
    CameraMounting,
    IbvsController,
    IbvsParams,
    PaperPController,
    PLawParams,
    RobotLimits,
)
from croprow_ros1.msg import CropRow
from croprow_ros1.nodes import _live, _params
from croprow_ros1.nodes._live import Health, InputStats, LiveParams
from croprow_ros1.nodes.camera_pose import CameraPose, RowMarkers, apply_camera_info, pose_params
from croprow_ros1.nodes.image_input import InputWatchdog, input_timeout_param
from croprow_ros1.nodes.ros_image import msg_to_detection
from croprow_ros1.params import derived, param
from croprow_ros1.perception.eor import EorParams

_POSE = pose_params()


@dataclass(frozen=True)
class ControllerParams:
    """Private (~) parameters of controller_node (ranges, units: the library fields')."""

    law: str = param('ibvs', "steering law: 'ibvs' (ViSP visual servoing) or 'p' (the paper's P "
                             "law; 'plaw', its older name, is read as 'p')", choices=LAWS)
    v: float = derived(PLawParams, 'v')
    max_v: float = derived(RobotLimits, 'max_v')
    max_omega: float = derived(RobotLimits, 'max_omega')
    p_alpha: float = derived(PLawParams, 'alpha')
    p_w_theta: float = derived(PLawParams, 'w_theta')
    p_w_offset: float = derived(PLawParams, 'w_offset')
    ibvs_gain: float = derived(IbvsParams, 'gain')
    ibvs_w_x: float = derived(IbvsParams, 'w_x')
    ibvs_w_theta: float = derived(IbvsParams, 'w_theta')
    ibvs_y_ref: float = derived(IbvsParams, 'y_ref')
    camera_height: float = derived(CameraMounting, 'height')
    camera_tilt_deg: float = derived(CameraMounting, 'tilt', scale=180.0 / math.pi, unit='deg')
    camera_forward: float = derived(CameraMounting, 'forward')
    wait_for_camera_info: bool = param(
        True, "ibvs: publish nothing until the first camera_info (false: start with the "
              "nominal D435i 640x480 intrinsics)")
    publish_on_invalid: bool = param(
        False, "publish a zero twist for an invalid row (false: nothing; the state machine "
               "holds the last twist through short dropouts, then stops)")
    queue_size: int = _params.queue_size(1)
    warn_period: float = _params.warn_period()
    input_timeout: float = input_timeout_param('camera_info (law ibvs)')
    camera_pose: str = _POSE['camera_pose']
    base_frame: str = _POSE['base_frame']
    camera_frame: str = _POSE['camera_frame']
    tf_timeout: float = _POSE['tf_timeout']
    publish_camera_tf: bool = _POSE['publish_camera_tf']
    publish_markers: bool = _POSE['publish_markers']

    def __post_init__(self):
        if self.law in LAW_ALIASES:
            object.__setattr__(self, 'law', LAW_ALIASES[self.law])
        _params.validate(self)
        self.law_params('p')  # both laws' cross-field checks, named by the node's fields
        self.law_params('ibvs')

    def limits(self) -> RobotLimits:
        return _params.build(self, RobotLimits)

    def law_params(self, law: str | None = None):
        """PLawParams or IbvsParams of ``law`` (default ~law); the IBVS camera is the nominal
        D435i until a camera_info arrives."""
        limits = self.limits()
        if (law or self.law) == 'p':
            return _params.build(self, PLawParams, limits=limits)
        # one ~v for both laws: it is derived from PLawParams.v, and IBVS imposes the same speed
        return _params.build(self, IbvsParams, v=self.v, limits=limits,
                             mounting=_params.build(self, CameraMounting))

    @classmethod
    def from_dict(cls, values: dict) -> ControllerParams:
        return _params.from_dict(cls, values)


class RowController:
    """ROS-free core: CropRow/RowDetection -> Twist (or None: publish nothing)."""

    def __init__(self, params: ControllerParams):
        self.params = params
        self.controller = self._make(params)
        self.camera = None           # scan-space CameraIntrinsics of the last camera_info
        self.last_problem = ''       # why the last compute returned None or a zero twist
        self.mounting = None         # camera mounting from tf (None: the ~camera_* parameters)
        self._lock = threading.Lock()

    @staticmethod
    def _make(params: ControllerParams):
        law = params.law_params()
        return PaperPController(law) if params.law == 'p' else IbvsController(law)

    def set_mounting(self, mount: CameraMounting) -> None:
        """The camera mounting from tf: the IBVS law is rebuilt around it (and stays so)."""
        self.mounting = mount
        self.set_params(self.params)

    def set_params(self, params: ControllerParams) -> None:
        """New parameters (live tuning): a new law object with the current camera_info."""
        if params.law == 'ibvs' and self.mounting is not None:
            controller = IbvsController(dataclasses.replace(params.law_params('ibvs'),
                                                            mounting=self.mounting))
        else:
            controller = self._make(params)
        with self._lock:
            if self.camera is not None and params.law == 'ibvs':
                controller.set_camera(self.camera)
            self.params, self.controller = params, controller

    @property
    def needs_camera_info(self) -> bool:
        return self.params.law == 'ibvs'

    def set_camera_info(self, k, width: int, height: int) -> bool:
        """New camera intrinsics (row-major K, image size); True when they changed.

        Raises ValueError for an unusable camera_info (the previous intrinsics stay)."""
        cam = CameraIntrinsics.from_camera_info(list(k), int(width), int(height))
        with self._lock:
            changed = cam != self.camera
            if changed and self.needs_camera_info:
                self.controller.set_camera(cam)  # may raise ValueError: keep the old one
            self.camera = cam
        return changed

    def compute(self, det):
        """Twist for a RowDetection, or None when nothing should be published."""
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
    msg = Twist()
    msg.linear.x = float(twist.v)
    msg.angular.z = float(twist.omega)
    return msg


class ControllerNode:
    """The rospy driver: parameters, subscribers, publisher, live tuning, /diagnostics."""

    def __init__(self):
        self.params = _params.load(ControllerParams, 'controller')
        self.core = RowController(self.params)
        self.pub = rospy.Publisher('cmd_vel_follow', Twist, queue_size=10)
        self.info_sub = rospy.Subscriber('camera_info', CameraInfo, self.on_camera_info,
                                         queue_size=1)
        self.rows = InputStats()
        self.live = LiveParams('controller', ControllerConfig, self.params, self.reconfigure)
        self.health = Health('controller', 'follow twist', self.fill_diagnostics)
        self.row_sub = rospy.Subscriber('crop_row', CropRow, self.on_row,
                                        queue_size=self.params.queue_size, tcp_nodelay=True)
        info = rospy.resolve_name('camera_info')
        self.info_watchdog = (InputWatchdog('controller', 'camera_info', info,
                                            self.params.input_timeout,
                                            types=('sensor_msgs/CameraInfo',))
                              if self.core.needs_camera_info else None)
        self.pose = CameraPose(self.params, self.core.set_mounting)
        self.markers = None
        if self.params.publish_markers:
            # The exit band is row_detector's: its parameters at start, then each live change
            # (dynamic_reconfigure's latched parameter_updates; remap it with the detector).
            band = (rospy.get_param('row_detector/eor_band_start', EorParams().band_start),
                    rospy.get_param('row_detector/eor_band_end', EorParams().band_end))
            self.markers = RowMarkers(self.params.base_frame, band)
            self.marker_pub = rospy.Publisher('row_markers', MarkerArray, queue_size=2)
            self.band_sub = rospy.Subscriber('row_detector/parameter_updates', ReconfigureConfig,
                                             self.on_detector_config, queue_size=1)
        rospy.loginfo('controller: law=%s v=%.2f m/s, %s%s -> %s', self.params.law, self.params.v,
                      rospy.resolve_name('crop_row'),
                      f' + {info}' if self.core.needs_camera_info else '',
                      rospy.resolve_name('cmd_vel_follow'))

    def on_detector_config(self, msg):
        """row_detector's live exit band -> the band marker (both values or none)."""
        values = {p.name: p.value for p in msg.doubles}
        if 'eor_band_start' not in values or 'eor_band_end' not in values:
            return
        try:  # the band's own checker (EorParams: ranges, start < end)
            eor = EorParams(band_start=values['eor_band_start'], band_end=values['eor_band_end'])
        except ValueError as exc:
            rospy.logwarn_throttle(self.params.warn_period,
                                   'controller: row_detector exit band ignored (%s)', exc)
            return
        self.markers.band = (eor.band_start, eor.band_end)

    def on_camera_info(self, msg):
        if self.info_watchdog is not None:
            self.info_watchdog.tick()
        self.pose.saw_frame(msg.header.frame_id)
        apply_camera_info('controller', msg, self.core.set_camera_info, lambda: self.core.camera,
                          self.params.warn_period)

    def on_row(self, msg):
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
        self.pose.saw_frame(msg.header.frame_id)
        if self.markers is not None and self.marker_pub.get_num_connections() > 0:
            try:
                self.marker_pub.publish(self.markers.build(msg, self.pose.mounting,
                                                           self.core.camera))
            except Exception as exc:  # markers are a debugging aid: never stop the control
                rospy.logwarn_throttle(self.params.warn_period, 'controller: markers: %s', exc)
        self.rows.add(rospy.get_time(), _live.latency(msg.header.stamp),
                      bool(det is not None and det.valid))

    def reconfigure(self, params: ControllerParams) -> None:
        self.params = params
        self.core.set_params(params)

    def fill_diagnostics(self, stat) -> None:
        s = self.rows.summary(rospy.get_time())
        level = _live.input_level('crop_row', s)
        problem = self.core.last_problem
        if level[0] == _live.OK and self.core.needs_camera_info and self.core.camera is None \
                and self.params.wait_for_camera_info:
            level = (_live.WARN, 'no camera_info yet: no follow twist')
        elif level[0] == _live.OK and problem and problem != 'invalid row':
            level = (_live.WARN, problem)
        cam = self.core.camera
        _live.fill_input(stat, 'crop_row', s, {
            'law': self.params.law, 'v [m/s]': self.params.v,
            'max_v [m/s]': self.params.max_v, 'max_omega [rad/s]': self.params.max_omega,
            'camera_info': 'none' if cam is None else f'fx={cam.fx:.1f} fy={cam.fy:.1f} px',
            'last problem': problem or 'none'}, level=level)


def main(argv=None):
    _params.run_node('controller', ControllerNode, argv)


__all__ = ['ControllerNode', 'ControllerParams', 'RowController', 'main', 'twist_to_msg']
