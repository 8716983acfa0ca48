"""Row-end state machine node: follow twist + CropRow -> robot twist, at a fixed rate.

Subscribes ``crop_row`` (croprow_ros1/CropRow; its freshness is judged by its ``header.stamp``,
the image's), ``cmd_vel_follow`` (geometry_msgs/Twist, from controller_node), ``odom``
(nav_msgs/Odometry: the exit's distance and heading hold, v*t without it; needed for the
headland turns of a field plan, ``~field_rows`` > 1) and ``camera_info``
(sensor_msgs/CameraInfo: the intrinsics of the rows' ground checks, the acquisition and the
line exit; the nominal D435i's until the first one). The camera mounting comes from tf
(``~base_frame`` -> the camera frame, as controller_node resolves it) or the ``~camera_*``
parameters (``~camera_pose``); on a
ROS-time timer (``~rate_hz`` >= 10 Hz, works with /use_sim_time) publishes ``cmd_vel``
(geometry_msgs/Twist: the follow twist while FOLLOWING, the exit manoeuvre while EXITING, in
WAITING the acquisition turn-in on the spot (``~acquire_turn_deg``, 0: none), zero otherwise and
whenever the input is stale or invalid) and ``row_state`` (croprow_ros1/RowState).
Service ``~reset`` (std_srvs/Empty): back to WAITING for the next row. When a headland turn
starts, when its re-acquisition starts and after the robot turned on the spot onto the rows it
calls ``~detector_reset`` (std_srvs/Empty, row_detector's ``~reset``): the end-of-row filter and
the row track belong to the row just left, then to the rows the turn swept across.
The logic is ``croprow_ros1.control.RowStateMachine``; this module only converts messages.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import rospy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import CameraInfo
from std_srvs.srv import Empty, EmptyResponse

from croprow_ros1.cfg import RowStateMachineConfig
from croprow_ros1.control import ExitParams, RowStateMachine, StateMachineParams
from croprow_ros1.control.params import CameraIntrinsics, CameraMounting, TurnParams
from croprow_ros1.msg import CropRow, RowState
from croprow_ros1.nodes import _live, _params
from croprow_ros1.nodes._live import Health, InputStats, LiveParams
from croprow_ros1.nodes.camera_pose import CameraPose, apply_camera_info, pose_params
from croprow_ros1.nodes.ros_image import msg_to_detection
from croprow_ros1.params import derived, param

_POSE = pose_params()


@dataclass(frozen=True)
class RowStateMachineParams:
    """Private (~) parameters of row_state_machine_node (ranges, units: the library fields').

    The exit band is row_detector's (``~eor_band_start/end``: the CropRow's ``eor_detected``);
    the velocity limits are controller_node's (``~max_v``/``~max_omega``: every follow twist,
    and so every exit command, is within them); this node clamps to the Husky's caps."""

    rate_hz: float = derived(StateMachineParams, 'rate_hz')
    row_timeout: float = derived(StateMachineParams, 'row_timeout')
    follow_timeout: float = derived(StateMachineParams, 'follow_timeout')
    invalid_grace: float = derived(StateMachineParams, 'invalid_grace')
    max_age: float = derived(StateMachineParams, 'max_age')
    min_confidence: float = derived(StateMachineParams, 'min_confidence')
    end_min_confidence: float = derived(StateMachineParams, 'end_min_confidence')
    end_approach: float = derived(StateMachineParams, 'end_approach')
    end_gate_px: float = derived(StateMachineParams, 'end_gate_px')
    good_window: float = derived(StateMachineParams, 'good_window')
    stop_share: float = derived(StateMachineParams, 'stop_share')
    full_share: float = derived(StateMachineParams, 'full_share')
    acquire_frames: int = derived(StateMachineParams, 'acquire_frames')
    acquire_turn_deg: float = derived(StateMachineParams, 'acquire_turn_deg')
    acquire_turn_omega: float = derived(StateMachineParams, 'acquire_turn_omega')
    recover_frames: int = derived(StateMachineParams, 'recover_frames')
    row_jump_max: float = derived(StateMachineParams, 'row_jump_max')
    row_jump_after: float = derived(StateMachineParams, 'row_jump_after')
    exit_confirm_frames: int = derived(StateMachineParams, 'exit_confirm_frames')
    end_hold: float = derived(StateMachineParams, 'end_hold')
    abort_frames: int = derived(StateMachineParams, 'abort_frames')
    abort_past_end: float = derived(StateMachineParams, 'abort_past_end')
    odom_timeout: float = derived(StateMachineParams, 'odom_timeout')
    eor_omega_window: float = derived(StateMachineParams, 'eor_omega_window')
    exit_decay: float = derived(ExitParams, 'decay')
    exit_duration: float = derived(ExitParams, 'duration')
    exit_distance: float = derived(ExitParams, 'distance')
    exit_past_end: float = derived(ExitParams, 'past_end')
    exit_mode: str = derived(ExitParams, 'mode')
    exit_heading_gain: float = derived(ExitParams, 'heading_gain')
    camera_height: float = derived(CameraMounting, 'height')
    camera_tilt_deg: float = derived(CameraMounting, 'tilt', scale=180.0 / math.pi, unit='deg')
    camera_forward: float = derived(CameraMounting, 'forward')
    camera_pose: str = _POSE['camera_pose']
    base_frame: str = _POSE['base_frame']
    camera_frame: str = _POSE['camera_frame']
    tf_timeout: float = _POSE['tf_timeout']
    publish_camera_tf: bool = param(False, "when the pose comes from the parameters: broadcast "
                                    "it as a static transform (controller_node does so by "
                                    "default: one broadcaster is enough)")
    field_rows: int = derived(TurnParams, 'rows')
    row_step: int = derived(TurnParams, 'row_step')
    alternate_turns: bool = derived(TurnParams, 'alternate')
    row_spacing: float = derived(TurnParams, 'row_spacing')
    turn_type: str = derived(TurnParams, 'turn_type')
    turn_radius: float = derived(TurnParams, 'turn_radius')
    min_turn_radius: float = derived(TurnParams, 'min_radius')
    headland_depth: float = derived(TurnParams, 'headland_depth')
    row_end_ahead: float = derived(TurnParams, 'row_end_ahead')
    row_end_uncertainty: float = derived(TurnParams, 'row_end_uncertainty')
    turn_margin: float = derived(TurnParams, 'margin')
    turn_speed: float = derived(TurnParams, 'speed')
    pivot_omega: float = derived(TurnParams, 'pivot_omega')
    turn_heading_gain: float = derived(TurnParams, 'heading_gain')
    turn_lateral_gain: float = derived(TurnParams, 'lateral_gain')
    turn_timeout: float = derived(TurnParams, 'timeout')
    acquire_speed: float = derived(TurnParams, 'acquire_speed')
    acquire_distance: float = derived(TurnParams, 'acquire_distance')
    acquire_max_offset: float = derived(TurnParams, 'acquire_max_offset')
    acquire_max_heading_deg: float = derived(TurnParams, 'acquire_max_heading_deg')
    acquire_max_lateral: float = derived(TurnParams, 'acquire_max_lateral')
    entry_max_lateral: float = derived(TurnParams, 'entry_max_lateral')
    entry_max_heading_deg: float = derived(TurnParams, 'entry_max_heading_deg')
    max_odom_error: float = derived(TurnParams, 'max_odom_error')
    robot_length: float = derived(TurnParams, 'body_length')
    robot_width: float = derived(TurnParams, 'body_width')
    track_width: float = derived(TurnParams, 'track_width')
    wheel_base: float = derived(TurnParams, 'wheel_base')
    wheel_width: float = derived(TurnParams, 'wheel_width')
    wheel_diameter: float = derived(TurnParams, 'wheel_diameter')
    detector_reset: str = param('row_detector/reset', "std_srvs/Empty service called when a "
                                "headland turn starts, when its re-acquisition starts and after "
                                "the robot turned on the spot onto the rows (row_detector's "
                                "~reset: its end-of-row filter and row track belong to the row "
                                "just left, then to the rows the turn swept across); '' = none",
                                'service')
    queue_size: int = _params.queue_size(10)
    warn_period: float = _params.warn_period()

    def __post_init__(self):
        _params.validate(self)
        self.machine_params()

    def mounting(self) -> CameraMounting:
        """The camera mounting of the ``~camera_*`` parameters (used until, or unless, tf
        gives one)."""
        return _params.build(self, CameraMounting)

    def machine_params(self) -> StateMachineParams:
        return _params.build(self, StateMachineParams, exit=_params.build(self, ExitParams),
                             turn=_params.build(self, TurnParams))

    @classmethod
    def from_dict(cls, values: dict) -> RowStateMachineParams:
        return _params.from_dict(cls, values)


@dataclass(frozen=True)
class Tick:
    """One timer tick's output."""

    v: float                # [m/s]
    omega: float            # [rad/s]
    state: str              # RowState name
    time_in_state: float    # [s]
    reason: str


class RowStateMachineDriver:
    """ROS-free core: messages in (with their arrival time ``now`` [s]), ticks out. Thread-safe."""

    def __init__(self, params: RowStateMachineParams):
        self.params = params
        self.machine = RowStateMachine(params.machine_params(), mounting=params.mounting())
        self.tf_mounting = None      # the camera mounting from tf (None: the ~camera_* values)
        self._lock = threading.Lock()
        self._state = self.machine.state
        self._since = math.nan
        self._resets_seen = 0

    def on_row(self, msg, now: float) -> None:
        """A CropRow arrived at ROS time ``now``; its ``header.stamp`` (the image's) decides its
        freshness. An undecodable one counts as an invalid row, a missing stamp as stale."""
        try:
            det = msg_to_detection(msg)
        except Exception:
            det = None
        try:
            stamp = msg.header.stamp.to_sec()
        except Exception:
            stamp = math.nan
        if stamp == 0.0:  # an unset stamp is no time at all
            stamp = math.nan
        with self._lock:
            self.machine.on_row(det, now, stamp)

    def on_odom(self, msg, now: float) -> None:
        """Wheel odometry (nav_msgs/Odometry): position (exit distance) and yaw (heading hold)."""
        try:
            p, q = msg.pose.pose.position, msg.pose.pose.orientation
            x, y = float(p.x), float(p.y)
            yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
        except (AttributeError, TypeError, ValueError):
            x = y = yaw = math.nan
        with self._lock:
            self.machine.on_odom(x, y, now, yaw)

    def on_follow(self, msg, now: float) -> None:
        """A follow twist arrived (non-finite components are zeroed by the machine)."""
        try:
            v, omega = float(msg.linear.x), float(msg.angular.z)
        except (AttributeError, TypeError, ValueError):
            v, omega = math.nan, math.nan
        with self._lock:
            self.machine.on_follow(v, omega, now)

    def set_params(self, params: RowStateMachineParams) -> None:
        """New parameters (live tuning); the state, its timers and the exit in progress stay."""
        machine_params = params.machine_params()
        with self._lock:
            self.params = params
            self.machine.params = machine_params
            self.machine.mounting = self.tf_mounting or params.mounting()

    def set_mounting(self, mount: CameraMounting) -> None:
        """The camera mounting from tf (it then stays, through live tuning too)."""
        with self._lock:
            self.tf_mounting = mount
            self.machine.mounting = mount

    def set_camera_info(self, k, width: int, height: int) -> bool:
        """New camera intrinsics (row-major K, image size) for the ground checks; True when
        they changed. Raises ValueError for an unusable camera_info (the previous stay)."""
        cam = CameraIntrinsics.from_camera_info(list(k), int(width), int(height))
        with self._lock:
            changed = cam != self.machine.camera
            self.machine.camera = cam
        return changed

    def reset(self, now: float) -> None:
        with self._lock:
            self.machine.reset(now, 'reset service')

    def detector_reset_due(self) -> bool:
        """True once each time the machine asks for a row detector reset
        (``RowStateMachine.detector_resets``: a headland turn started, its re-acquisition
        started, the robot turned on the spot onto the rows): the node then calls
        ``~detector_reset``. The re-acquisition's reset: a U turn of two rows ended on the
        target row while the track held a neighbour the last arc swept across; the approach
        never saw its row and drifted onto the crop."""
        with self._lock:
            n = self.machine.detector_resets
        new = n > self._resets_seen
        self._resets_seen = n
        return new

    def tick(self, now: float) -> Tick:
        with self._lock:
            m = self.machine
            v, omega = m.command(now)
            state = m.state
            if state != self._state or not math.isfinite(self._since):
                last = m.transitions[-1] if m.transitions else None
                self._since = last.time if last is not None and last.target == state else now
                if not math.isfinite(self._since):
                    self._since = now
                self._state = state
            since = self._since
            reason = m.reason
        dt = now - since if math.isfinite(now) and math.isfinite(since) else 0.0
        return Tick(float(v), float(omega), str(state), max(0.0, dt), reason)


class RowStateMachineNode:
    """The rospy driver: parameters, subscribers, timer, publishers, ~reset service, live
    tuning, /diagnostics."""

    def __init__(self):
        self.params = _params.load(RowStateMachineParams, 'row_state_machine')
        self.core = RowStateMachineDriver(self.params)
        self.pose = CameraPose(self.params, self.core.set_mounting, node='row_state_machine')
        self._last_state = None
        self.cmd_pub = rospy.Publisher('cmd_vel', Twist, queue_size=10)
        self.state_pub = rospy.Publisher('row_state', RowState, queue_size=10)
        self.row_sub = rospy.Subscriber('crop_row', CropRow, self.on_row,
                                        queue_size=self.params.queue_size, tcp_nodelay=True)
        self.follow_sub = rospy.Subscriber('cmd_vel_follow', Twist, self.on_follow,
                                           queue_size=self.params.queue_size, tcp_nodelay=True)
        self.odom_sub = rospy.Subscriber('odom', Odometry, self.on_odom, queue_size=10)
        self.info_sub = rospy.Subscriber('camera_info', CameraInfo, self.on_camera_info,
                                         queue_size=1)
        self.reset_srv = rospy.Service('~reset', Empty, self.on_reset)
        self._detector_reset = (rospy.ServiceProxy(self.params.detector_reset, Empty)
                                if self.params.detector_reset else None)
        self.rows, self.follows = InputStats(), InputStats()
        self._tick = None
        self.live = LiveParams('row_state_machine', RowStateMachineConfig, self.params,
                               self.reconfigure)
        self.health = Health('row_state_machine', 'cmd_vel',
                             self.fill_diagnostics)
        rospy.on_shutdown(self.on_shutdown)
        # ROS time (sim time under /use_sim_time); reset=True survives a clock jumping back.
        self.timer = rospy.Timer(rospy.Duration(1.0 / self.params.rate_hz), self.on_timer,
                                 reset=True)
        rospy.loginfo('row_state_machine: %.1f Hz, %s + %s -> %s, %s', self.params.rate_hz,
                      rospy.resolve_name('crop_row'), rospy.resolve_name('cmd_vel_follow'),
                      rospy.resolve_name('cmd_vel'), rospy.resolve_name('row_state'))

    def _now(self) -> float:
        return rospy.get_time()

    def on_row(self, msg):
        now = self._now()
        self.core.on_row(msg, now)
        self.pose.saw_frame(getattr(getattr(msg, 'header', None), 'frame_id', ''))
        self.rows.add(now, _live.latency(getattr(getattr(msg, 'header', None), 'stamp', None)),
                      bool(getattr(msg, 'valid', False)))

    def on_follow(self, msg):
        now = self._now()
        self.core.on_follow(msg, now)
        self.follows.add(now)
        # A fresh row's twist goes out at once (image -> cmd_vel latency), not on the next tick;
        # the timer keeps the fixed-rate output (and the watchdog) between rows.
        self.on_timer(None)

    def on_odom(self, msg):
        self.core.on_odom(msg, self._now())

    def on_camera_info(self, msg):
        self.pose.saw_frame(msg.header.frame_id)
        apply_camera_info('row_state_machine', msg, self.core.set_camera_info,
                          lambda: self.core.machine.camera, self.params.warn_period)

    def reconfigure(self, params: RowStateMachineParams) -> None:
        self.params = params
        self.core.set_params(params)

    def fill_diagnostics(self, stat) -> None:
        now = self._now()
        tick = self._tick
        state = tick.state if tick is not None else 'not started'
        reason = tick.reason if tick is not None else ''
        rows, follows = self.rows.summary(now), self.follows.summary(now)
        if state == 'SAFE_STOP':
            level = (_live.WARN, f'SAFE_STOP: {reason}')
        else:
            level = (_live.OK, f'{state}' + (f': {reason}' if reason else ''))
        _live.fill_input(stat, 'crop_row', rows, {
            'state': state,
            'time in state [s]': f'{tick.time_in_state:.2f}' if tick is not None else 'n/a',
            'last transition reason': reason or 'none',
            'cmd_vel [m/s, rad/s]': (f'{tick.v:.3f}, {tick.omega:.3f}' if tick is not None
                                     else 'n/a'),
            **_live.summary_values('cmd_vel_follow', follows)}, level=level)

    def on_reset(self, _req):
        self.core.reset(self._now())
        rospy.loginfo('row_state_machine: reset -> WAITING')
        return EmptyResponse()

    def on_timer(self, _event):
        stamp = rospy.Time.now()
        try:
            tick = self.core.tick(stamp.to_sec())
        except Exception as exc:  # never leave the robot on its last command
            rospy.logerr_throttle(self.params.warn_period, 'row_state_machine: %s', exc)
            tick = Tick(0.0, 0.0, 'SAFE_STOP', 0.0, f'internal error: {exc}')
        self._tick = tick
        if self.core.detector_reset_due() and self._detector_reset is not None:
            threading.Thread(target=self._reset_detector, daemon=True).start()
        cmd = Twist()
        cmd.linear.x, cmd.angular.z = tick.v, tick.omega
        self.cmd_pub.publish(cmd)
        msg = RowState()
        msg.header.stamp = stamp
        msg.state = getattr(RowState, tick.state, RowState.SAFE_STOP)
        msg.state_name = tick.state
        msg.time_in_state = tick.time_in_state
        msg.reason = tick.reason
        self.state_pub.publish(msg)
        if tick.state != self._last_state:
            log = rospy.logwarn if tick.state == 'SAFE_STOP' else rospy.loginfo
            if self._last_state is None:
                log('row_state_machine: state %s', tick.state)
            else:
                log('row_state_machine: %s -> %s (%s)', self._last_state, tick.state, tick.reason)
            self._last_state = tick.state

    def _reset_detector(self):
        try:
            self._detector_reset.wait_for_service(timeout=1.0)
            self._detector_reset()
            rospy.loginfo('row_state_machine: %s called (%s)', self._detector_reset.resolved_name,
                          self._tick.state.lower() if self._tick is not None else 'turn')
        except Exception as exc:  # the turn runs on odometry; the tracker's gate drops the old row
            rospy.logwarn('row_state_machine: %s not called (%s)', self.params.detector_reset, exc)

    def on_shutdown(self):
        try:
            self.timer.shutdown()
            self.cmd_pub.publish(Twist())  # leave the robot with a zero command
        except Exception:
            pass


def main(argv=None):
    _params.run_node('row_state_machine', RowStateMachineNode, argv)


__all__ = ['RowStateMachineDriver', 'RowStateMachineNode', 'RowStateMachineParams', 'Tick',
           'main']
