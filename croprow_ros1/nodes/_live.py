"""Field tuning and health of the nodes: dynamic_reconfigure servers and /diagnostics.

Live tuning: each node with tunable parameters (``croprow_ros1.params.param(tunable=True)``)
runs a dynamic_reconfigure server of its generated ``croprow_ros1.cfg.<Name>Config`` (cfg/*.cfg,
generated from the same specs). A change is checked by rebuilding the node's parameter
dataclass (the one range checker, cross-field rules included); a rejected change is logged and
the server keeps, and reports back, the values in force.

Health: each node publishes one diagnostic_msgs/DiagnosticStatus on /diagnostics at 1 Hz
(diagnostic_updater): its input rate, latency (ROS time now minus the input's header stamp at the
output), the share of valid results, what it runs (model, backend, law) and, for the state
machine, its state and the reason of its last transition. OK while inputs arrive; WARN when the
input is stale (``STALE_AFTER_S``) or the valid share is below ``MIN_VALID_SHARE``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, fields, replace

import diagnostic_updater
import rospy
from diagnostic_msgs.msg import DiagnosticStatus
from dynamic_reconfigure.server import Server

from croprow_ros1.params import ParamError

#: An input older than this is stale: a camera at >= 5 Hz delivers ten frames in this time [s].
STALE_AFTER_S = 2.0
#: Below this share of valid rows over the window the detection is doubtful (WARN) [-].
MIN_VALID_SHARE = 0.5
#: Sliding window of the input statistics [s].
WINDOW_S = 5.0
#: Diagnostics publication period [s] (diagnostic_updater's usual 1 Hz).
DIAGNOSTIC_PERIOD_S = 1.0

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


@dataclass
class InputSummary:
    count: int               # inputs in the window
    rate_hz: float           # inputs per second over the window (nan: fewer than 2)
    latency_p50_ms: float    # median latency [ms] (nan: none measured)
    latency_max_ms: float
    valid_share: float       # share of valid results (nan: none counted)
    age_s: float             # time since the last input [s] (inf: none yet)


class InputStats:
    """Sliding-window statistics of one input topic (ROS-free; times in seconds)."""

    def __init__(self, window: float = WINDOW_S):
        self.window = float(window)
        self._events: deque[tuple[float, float, bool | None]] = deque()
        self.total = 0

    def add(self, now: float, latency: float = math.nan, valid: bool | None = None) -> None:
        """One input at ``now``, with its latency [s] and validity when known."""
        self._events.append((float(now), float(latency), valid))
        self.total += 1
        self._trim(now)

    def _trim(self, now: float) -> None:
        while self._events and self._events[0][0] < now - self.window:
            self._events.popleft()

    def summary(self, now: float) -> InputSummary:
        self._trim(now)
        ev = list(self._events)
        times = [t for t, _, _ in ev]
        rate = (len(ev) - 1) / (times[-1] - times[0]) if len(ev) >= 2 and times[-1] > times[0] \
            else math.nan
        lat = sorted(x * 1000.0 for _, x, _ in ev if math.isfinite(x))
        p50 = lat[len(lat) // 2] if lat else math.nan
        valid = [v for _, _, v in ev if v is not None]
        share = sum(valid) / len(valid) if valid else math.nan
        age = now - times[-1] if ev else math.inf
        return InputSummary(len(ev), rate, p50, lat[-1] if lat else math.nan, share, age)


def input_level(topic: str, s: InputSummary, check_valid: bool = True) -> tuple[int, str]:
    """(level, message) of an input: WARN when stale or mostly invalid."""
    if not math.isfinite(s.age_s):
        return WARN, f'no {topic} yet'
    if s.age_s > STALE_AFTER_S:
        return WARN, f'no {topic} for {s.age_s:.1f} s'
    if check_valid and math.isfinite(s.valid_share) and s.valid_share < MIN_VALID_SHARE:
        return WARN, f'only {100 * s.valid_share:.0f} % valid rows'
    return OK, 'ok'


def summary_values(topic: str, s: InputSummary) -> dict[str, str]:
    """Key/values of an input summary, as rqt_robot_monitor lists them."""
    def num(x, fmt):
        return format(x, fmt) if math.isfinite(x) else 'n/a'
    return {f'{topic} rate [Hz]': num(s.rate_hz, '.1f'),
            f'{topic} latency p50 [ms]': num(s.latency_p50_ms, '.1f'),
            f'{topic} latency max [ms]': num(s.latency_max_ms, '.1f'),
            f'{topic} valid share': num(s.valid_share, '.2f'),
            f'{topic} age [s]': num(s.age_s, '.2f')}


def apply_changes(params, config: dict):
    """``params`` with the tunable values of a dynamic_reconfigure ``config``: (new params,
    None), or (the old params, the ParamError) when the change is out of range."""
    names = {f.name for f in fields(params)}
    changes = {k: v for k, v in config.items() if k in names and getattr(params, k) != v}
    if not changes:
        return params, None
    try:
        return replace(params, **changes), None
    except ParamError as exc:
        return params, exc


class LiveParams:
    """A node's dynamic_reconfigure server: ``on_change(new_params)`` applies a valid change."""

    def __init__(self, node: str, config_type, params, on_change):
        self.node = node
        self.params = params
        self.on_change = on_change
        self.server = Server(config_type, self._callback)

    def _callback(self, config, level):
        new, err = apply_changes(self.params, config)
        if err is not None:
            rospy.logwarn('%s: rejected reconfigure: %s (keeping the values in force)',
                          self.node, err)
        elif new is not self.params:
            try:
                self.on_change(new)
            except ValueError as exc:   # a library rule the dataclass did not see
                rospy.logwarn('%s: rejected reconfigure: %s', self.node, exc)
                new = self.params
            else:
                rospy.loginfo('%s: reconfigured %s', self.node, ', '.join(
                    f'{f.name}={getattr(new, f.name)!r}' for f in fields(new)
                    if getattr(new, f.name) != getattr(self.params, f.name)))
            self.params = new
        for key in config:
            if hasattr(self.params, key):
                config[key] = getattr(self.params, key)
        return config


class Health:
    """The node's diagnostic_updater: one task ``name`` filled by ``fill(stat)`` each second;
    diagnostic_updater names the status '<node name>: <name>' (e.g. 'controller: follow twist')."""

    def __init__(self, node: str, name: str, fill):
        self.updater = diagnostic_updater.Updater()
        self.updater.setHardwareID('croprow_ros1')
        self._fill = fill
        self.updater.add(name, self._run)
        self.timer = rospy.Timer(rospy.Duration(DIAGNOSTIC_PERIOD_S), self._tick)

    def _run(self, stat):
        try:
            self._fill(stat)
        except Exception as exc:   # a diagnostics bug must not take the node down
            stat.summary(ERROR, f'diagnostics failed: {type(exc).__name__}: {exc}')
        return stat

    def _tick(self, _event):
        self.updater.update()

    def force(self):
        self.updater.force_update()


def latency(stamp) -> float:
    """ROS time now minus a header stamp [s] (nan for an unset stamp)."""
    if stamp is None or stamp.is_zero():
        return math.nan
    return (rospy.Time.now() - stamp).to_sec()


def fill_input(stat, topic: str, s: InputSummary, extra: dict | None = None,
               check_valid: bool = True, level: tuple[int, str] | None = None) -> None:
    lvl, msg = level or input_level(topic, s, check_valid)
    stat.summary(lvl, msg)
    for k, v in summary_values(topic, s).items():
        stat.add(k, v)
    for k, v in (extra or {}).items():
        stat.add(k, str(v))
