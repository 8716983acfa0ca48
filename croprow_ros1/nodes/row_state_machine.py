"""Row-end state machine node: follow twist + CropRow -> robot twist, at a fixed rate.

Subscribes ``crop_row`` (croprow_ros1/CropRow; freshness judged by its ``header.stamp``, the
image's), ``cmd_vel_follow`` (geometry_msgs/Twist, from controller_node) and ``odom``
(nav_msgs/Odometry, optional: the exit's distance; v*t without it); on a ROS-time timer
(``~rate`` >= 10 Hz, works with /use_sim_time) publishes ``cmd_vel`` (geometry_msgs/Twist: the
follow twist while FOLLOWING, the exit manoeuvre while EXITING, zero otherwise and whenever the
input is stale or invalid) and ``row_state`` (croprow_ros1/RowState). Service ``~reset``
(std_srvs/Empty): back to WAITING for the next row.
The logic is ``croprow_ros1.control.RowStateMachine``; this module only converts messages.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

from croprow_ros1 import SCAN_SIZE
from croprow_ros1.nodes import _params


@dataclass(frozen=True)
class RowStateMachineParams:
    """Private (~) parameters of row_state_machine_node. Units in brackets."""

    rate: float = 30.0              # cmd_vel / row_state publication rate [Hz], [10, 1000]
    row_timeout: float = 0.3        # no fresh CropRow (image stamp) for longer -> SAFE_STOP [s], (0, 5]
    follow_timeout: float = 0.5     # no cmd_vel_follow for longer (FOLLOWING) -> SAFE_STOP [s], (0, 5]
    invalid_grace: float = 0.3      # no good row (image stamp) for longer (FOLLOWING) -> SAFE_STOP
    #                                 [s], [0, 10]
    max_age: float = 0.25           # a CropRow whose image stamp is older than this on arrival is
    #                                 stale (not good) [s], (0, 5]
    min_confidence: float = 0.1     # a good row: valid, fresh, not the fallback anchor, confidence
    #                                 >= this [-], [0, 1]
    good_window: float = 1.0        # window of the good-row share [s], (0, 10]
    stop_share: float = 0.5         # good-row share below this -> SAFE_STOP [-], [0, 1]
    full_share: float = 0.8         # full speed at or above this share, slower below [-],
    #                                 [stop_share, 1]
    acquire_frames: int = 3         # consecutive good rows WAITING -> FOLLOWING [frames], >= 1
    recover_frames: int = 2         # consecutive good rows SAFE_STOP -> FOLLOWING [frames], >= 1
    exit_confirm_frames: int = 3    # consecutive fresh in-band filtered EORs -> EXITING [frames], >= 1
    end_hold: float = 1.0           # end-of-row frames (shifts 3 after good rows with the end in
    #                                 view) hold the follow twist this long to confirm it [s], [0, 5]
    abort_frames: int = 3           # consecutive good full rows while EXITING -> FOLLOWING
    #                                 (false end of row) [frames], >= 1
    eor_band_start: float = 0.4     # exit band start [fraction of H = 512 px], [0, 1)
    eor_band_end: float = 0.6       # exit band end [fraction of H], (eor_band_start, 1]
    eor_omega_window: float = 1.0   # omega_EOR = mean follow omega over this window [s], [0, 10]
    exit_decay: float = 0.01        # exit manoeuvre decay lambda [1/s], [0, 10]
    exit_duration: float = 20.0     # exit manoeuvre time bound T_e until HALTED [s], (0, 600]
    exit_distance: float = 3.0      # exit manoeuvre distance bound until HALTED [m], (0, 50]
    odom_timeout: float = 0.5       # odom older than this: exit distance by v*t [s], (0, 5]
    max_v: float = 1.0              # |v| limit [m/s], (0, 1.0] (Husky cap)
    max_omega: float = 2.0          # |omega| limit [rad/s], (0, 2.0] (Husky cap)
    queue_size: int = 10            # crop_row / cmd_vel_follow queues [messages], >= 1
    warn_period: float = 5.0        # minimum period of repeated warnings [s], > 0

    def __post_init__(self):
        _params.require(self.queue_size >= 1, f"~queue_size must be >= 1, got {self.queue_size}")
        _params.in_range('warn_period', self.warn_period, 0.0, lo_open=True)
        _params.in_range('eor_band_start', self.eor_band_start, 0.0, 1.0, hi_open=True)
        _params.in_range('eor_band_end', self.eor_band_end, self.eor_band_start, 1.0,
                         lo_open=True)
        try:
            self.machine_params()
        except ValueError as exc:
            name = str(exc).split(' ', 1)[0]
            table = {'rate_hz': 'rate', 'decay': 'exit_decay', 'duration': 'exit_duration',
                     'distance': 'exit_distance'}
            raise ValueError(f"~{table.get(name, name)}: {exc}") from None

    def machine_params(self):
        from croprow_ros1.control import ExitParams, RobotLimits, StateMachineParams

        return StateMachineParams(
            rate_hz=self.rate, row_timeout=self.row_timeout, follow_timeout=self.follow_timeout,
            invalid_grace=self.invalid_grace, max_age=self.max_age,
            min_confidence=self.min_confidence, good_window=self.good_window,
            stop_share=self.stop_share, full_share=self.full_share,
            acquire_frames=self.acquire_frames, recover_frames=self.recover_frames,
            eor_band=(self.eor_band_start * SCAN_SIZE, self.eor_band_end * SCAN_SIZE),
            exit_confirm_frames=self.exit_confirm_frames, abort_frames=self.abort_frames,
            end_hold=self.end_hold,
            odom_timeout=self.odom_timeout, eor_omega_window=self.eor_omega_window,
            exit=ExitParams(decay=self.exit_decay, duration=self.exit_duration,
                            distance=self.exit_distance),
            limits=RobotLimits(max_v=self.max_v, max_omega=self.max_omega))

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
        from croprow_ros1.control import RowStateMachine

        self.params = params
        self.machine = RowStateMachine(params.machine_params())
        self._lock = threading.Lock()
        self._state = self.machine.state
        self._since = math.nan

    def on_row(self, msg, now: float) -> None:
        """A CropRow arrived at ROS time ``now``; its ``header.stamp`` (the image's) decides its
        freshness. An undecodable one counts as an invalid row, a missing stamp as stale."""
        from croprow_ros1.nodes.ros_image import msg_to_detection

        try:
            det = msg_to_detection(msg)
        except Exception:
            det = None
        try:
            stamp = msg.header.stamp.to_sec()
        except Exception:
            stamp = float('nan')
        if stamp == 0.0:  # an unset stamp is no time at all
            stamp = float('nan')
        with self._lock:
            self.machine.on_row(det, now, stamp)

    def on_odom(self, msg, now: float) -> None:
        """Wheel odometry (nav_msgs/Odometry): the position counts the exit's distance."""
        try:
            x, y = float(msg.pose.pose.position.x), float(msg.pose.pose.position.y)
        except (AttributeError, TypeError, ValueError):
            x, y = math.nan, math.nan
        with self._lock:
            self.machine.on_odom(x, y, now)

    def on_follow(self, msg, now: float) -> None:
        """A follow twist arrived (non-finite components are zeroed by the machine)."""
        try:
            v, omega = float(msg.linear.x), float(msg.angular.z)
        except (AttributeError, TypeError, ValueError):
            v, omega = math.nan, math.nan
        with self._lock:
            self.machine.on_follow(v, omega, now)

    def reset(self, now: float) -> None:
        with self._lock:
            self.machine.reset(now, 'reset service')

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
    """The rospy driver: parameters, subscribers, timer, publishers, ~reset service."""

    def __init__(self):
        import rospy
        from geometry_msgs.msg import Twist
        from std_srvs.srv import Empty

        from croprow_ros1.msg import CropRow, RowState

        self._rospy = rospy
        self._Twist, self._RowState = Twist, RowState
        self.params = _params.load(RowStateMachineParams, rospy, 'row_state_machine')
        self.core = RowStateMachineDriver(self.params)
        self._last_state = None
        self.cmd_pub = rospy.Publisher('cmd_vel', Twist, queue_size=10)
        self.state_pub = rospy.Publisher('row_state', RowState, queue_size=10)
        self.row_sub = rospy.Subscriber('crop_row', CropRow, self.on_row,
                                        queue_size=self.params.queue_size)
        self.follow_sub = rospy.Subscriber('cmd_vel_follow', Twist, self.on_follow,
                                           queue_size=self.params.queue_size)
        self.odom_sub = None
        try:
            from nav_msgs.msg import Odometry
        except ImportError:
            rospy.logwarn('row_state_machine: nav_msgs missing, exit distance by v*t only')
        else:
            self.odom_sub = rospy.Subscriber('odom', Odometry, self.on_odom, queue_size=10)
        self.reset_srv = rospy.Service('~reset', Empty, self.on_reset)
        rospy.on_shutdown(self.on_shutdown)
        # ROS time (sim time under /use_sim_time); reset=True survives a clock jumping back.
        self.timer = rospy.Timer(rospy.Duration(1.0 / self.params.rate), self.on_timer,
                                 reset=True)
        rospy.loginfo('row_state_machine: %.1f Hz, %s + %s -> %s, %s', self.params.rate,
                      rospy.resolve_name('crop_row'), rospy.resolve_name('cmd_vel_follow'),
                      rospy.resolve_name('cmd_vel'), rospy.resolve_name('row_state'))

    def _now(self) -> float:
        return self._rospy.get_time()

    def on_row(self, msg):
        self.core.on_row(msg, self._now())

    def on_follow(self, msg):
        self.core.on_follow(msg, self._now())

    def on_odom(self, msg):
        self.core.on_odom(msg, self._now())

    def on_reset(self, _req):
        from std_srvs.srv import EmptyResponse

        self.core.reset(self._now())
        self._rospy.loginfo('row_state_machine: reset -> WAITING')
        return EmptyResponse()

    def on_timer(self, _event):
        rospy = self._rospy
        stamp = rospy.Time.now()
        try:
            tick = self.core.tick(stamp.to_sec())
        except Exception as exc:  # never leave the robot on its last command
            rospy.logerr_throttle(self.params.warn_period, 'row_state_machine: %s', exc)
            tick = Tick(0.0, 0.0, 'SAFE_STOP', 0.0, f'internal error: {exc}')
        cmd = self._Twist()
        cmd.linear.x, cmd.angular.z = tick.v, tick.omega
        self.cmd_pub.publish(cmd)
        msg = self._RowState()
        msg.header.stamp = stamp
        msg.state = getattr(self._RowState, tick.state, self._RowState.SAFE_STOP)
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

    def on_shutdown(self):
        try:
            self.timer.shutdown()
            self.cmd_pub.publish(self._Twist())  # leave the robot with a zero command
        except Exception:
            pass


def main(argv=None):
    _params.run_node('row_state_machine', RowStateMachineNode, argv)


__all__ = ['RowStateMachineDriver', 'RowStateMachineNode', 'RowStateMachineParams', 'Tick',
           'main']
