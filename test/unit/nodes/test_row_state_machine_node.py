"""ROS-free parts of row_state_machine_node: parameters, ticks, watchdog, reset, bad input."""

import math

import pytest
from geometry_msgs.msg import Twist

from croprow_ros1.nodes.ros_image import detection_to_msg
from croprow_ros1.nodes.row_state_machine import RowStateMachineDriver, RowStateMachineParams
from croprow_ros1.perception.detection import RowDetection

GOOD = detection_to_msg(RowDetection.from_points(250.0, 0.0, 270.0, 511.0, confidence=0.7))
BAD = detection_to_msg(RowDetection.invalid())


def stamped(msg, t):
    """A copy of ``msg`` with header.stamp = t [s] (the image's stamp)."""
    import copy

    import genpy

    out = copy.deepcopy(msg)
    out.header.stamp = genpy.Time.from_sec(max(0.0, t))
    return out


def follow(v=0.5, omega=-0.2):
    t = Twist()
    t.linear.x, t.angular.z = v, omega
    return t


def test_node_parameters_build_the_library_parameters():
    from croprow_ros1.control import ExitParams, StateMachineParams

    p = RowStateMachineParams(exit_past_end=0.0, rate_hz=30.0, row_timeout=0.4, follow_timeout=0.6,
                              invalid_grace=0.7, min_confidence=0.1, acquire_frames=4,
                              recover_frames=3, exit_confirm_frames=2, eor_omega_window=0.5,
                              exit_decay=0.02, exit_duration=15.0, max_age=0.2,
                              stop_share=0.4, full_share=0.7, abort_frames=2,
                              exit_distance=2.5, end_hold=0.8, abort_past_end=0.3)
    assert p.machine_params() == StateMachineParams(
        rate_hz=30.0, row_timeout=0.4, follow_timeout=0.6, invalid_grace=0.7,
        min_confidence=0.1, acquire_frames=4, recover_frames=3, exit_confirm_frames=2,
        eor_omega_window=0.5, max_age=0.2, stop_share=0.4, full_share=0.7, abort_frames=2,
        end_hold=0.8, abort_past_end=0.3,
        exit=ExitParams(past_end=0.0, decay=0.02, duration=15.0, distance=2.5))
    assert RowStateMachineParams().machine_params() == StateMachineParams()


@pytest.mark.parametrize('values, match', [
    ({'rate_hz': 5.0}, r'~rate_hz must be finite and in \[10, 1000\]'),
    ({'rate_hz': 'fast'}, '~rate_hz must be a number'),
    ({'row_timeout': 0.0}, '~row_timeout '),
    ({'follow_timeout': 5.5}, '~follow_timeout '),
    ({'invalid_grace': -0.1}, '~invalid_grace '),
    ({'min_confidence': 1.1}, '~min_confidence '),
    ({'acquire_frames': 0}, '~acquire_frames must be finite and >= 1'),
    ({'acquire_frames': 2.5}, '~acquire_frames must be an integer'),
    ({'recover_frames': 0}, '~recover_frames '),
    ({'exit_confirm_frames': 0}, '~exit_confirm_frames '),
    ({'eor_omega_window': 11.0}, '~eor_omega_window '),
    ({'exit_duration': 0.0}, '~exit_duration '),
    ({'exit_decay': -1.0}, '~exit_decay '),
    ({'queue_size': 0}, '~queue_size '),
    ({'warn_period': 0.0}, '~warn_period '),
])
def test_bad_parameters_fail_fast(values, match):
    with pytest.raises(ValueError, match='^' + match):
        RowStateMachineParams.from_dict(values)


def run(driver, t0, t1, rows=True, follows=True, dt=0.05, row_period=0.1, msg=GOOD,
        latency=0.05):
    """Simulate [t0, t1): rows every row_period (and a follow twist after each), ticks every dt;
    each row arrives ``latency`` s after its image stamp."""
    ticks, t, next_row = [], t0, t0
    while t < t1 - 1e-9:
        if rows and t >= next_row - 1e-9:
            driver.on_row(stamped(msg, t - latency), t)
            if follows:
                driver.on_follow(follow(), t + 0.01)
            next_row += row_period
        ticks.append(driver.tick(t + 0.02))
        t += dt
    return ticks


def test_follows_then_stops_when_rows_go_stale():
    d = RowStateMachineDriver(RowStateMachineParams())
    assert d.tick(0.0).state == 'WAITING'
    ticks = run(d, 0.0, 2.0)
    assert ticks[-1].state == 'FOLLOWING'
    assert (ticks[-1].v, ticks[-1].omega) == pytest.approx((0.5, -0.2))
    assert ticks[-1].time_in_state > 1.0
    stale = run(d, 2.0, 3.0, rows=False)
    assert stale[-1].state == 'SAFE_STOP' and (stale[-1].v, stale[-1].omega) == (0.0, 0.0)
    assert 'crop_row' in stale[-1].reason
    assert 0.5 < stale[-1].time_in_state < 0.9  # since last row + row_timeout (~2.2 s)
    again = run(d, 3.0, 4.0)
    assert again[-1].state == 'FOLLOWING'


def test_no_follow_twist_is_a_safe_stop():
    d = RowStateMachineDriver(RowStateMachineParams())
    ticks = run(d, 0.0, 2.0, follows=False)
    stops = [t for t in ticks if t.state == 'SAFE_STOP']
    assert stops and 'follow' in stops[0].reason
    assert all((t.v, t.omega) == (0.0, 0.0) for t in ticks)


def test_invalid_rows_stop_after_the_grace_time():
    d = RowStateMachineDriver(RowStateMachineParams())
    run(d, 0.0, 1.0)
    ticks = run(d, 1.0, 2.0, msg=BAD)
    assert ticks[-1].state == 'SAFE_STOP' and (ticks[-1].v, ticks[-1].omega) == (0.0, 0.0)


def test_nan_follow_twist_and_garbage_messages_give_zero():
    d = RowStateMachineDriver(RowStateMachineParams())
    run(d, 0.0, 1.0)
    d.on_follow(follow(float('nan'), 0.3), 1.0)
    tick = d.tick(1.01)
    assert (tick.v, tick.omega) == (0.0, 0.0)
    d.on_follow(object(), 1.02)   # not a Twist at all
    d.on_row(object(), 1.03)      # not a CropRow: counts as an invalid row
    tick = d.tick(1.04)
    assert all(math.isfinite(x) for x in (tick.v, tick.omega, tick.time_in_state))


def test_twists_are_clamped():
    # limits are controller_node's (~max_v/~max_omega); here the Husky's caps guard the output
    d = RowStateMachineDriver(RowStateMachineParams())
    run(d, 0.0, 1.0)
    d.on_follow(follow(1.5, -5.0), 1.0)
    tick = d.tick(1.01)
    assert (tick.v, tick.omega) == pytest.approx((1.0, -2.0))


def test_end_of_row_exit_then_reset_for_the_next_row():
    d = RowStateMachineDriver(RowStateMachineParams(exit_duration=1.0, row_timeout=5.0))
    run(d, 0.0, 1.0)
    eor = RowDetection.from_points(250.0, 204.0, 270.0, 511.0, confidence=0.7, shifts=2,
                                   eor_raw=250.0)
    eor.eor_filtered, eor.eor_detected = 250.0, True
    for k in range(3):  # exit_confirm_frames
        d.on_row(stamped(detection_to_msg(eor), 0.95 + 0.02 * k), 1.0 + 0.02 * k)
    d.on_follow(follow(), 1.041)
    tick = d.tick(1.05)
    assert tick.state == 'EXITING' and tick.v == pytest.approx(0.5)
    assert tick.omega == pytest.approx(-0.2 * math.exp(-0.01 * 0.01), rel=1e-3)
    assert d.tick(2.1).state == 'HALTED'
    d.reset(2.2)
    tick = d.tick(2.25)
    assert tick.state == 'WAITING' and (tick.v, tick.omega) == (0.0, 0.0)
    assert tick.reason == 'reset service'


def test_freshness_is_judged_by_the_header_stamp():
    """Rows that arrive on time but carry an old image stamp (a slow pipeline) stop the robot."""
    d = RowStateMachineDriver(RowStateMachineParams())
    assert run(d, 0.0, 1.0)[-1].state == 'FOLLOWING'
    ticks = run(d, 1.0, 2.0, latency=0.4)
    assert ticks[-1].state == 'SAFE_STOP' and (ticks[-1].v, ticks[-1].omega) == (0.0, 0.0)
    zero = next(i for i, t in enumerate(ticks) if (t.v, t.omega) == (0.0, 0.0))
    assert zero * 0.05 <= 0.35
    # an unset stamp (0) is no time at all: never a good row
    d2 = RowStateMachineDriver(RowStateMachineParams())
    for k in range(10):
        d2.on_row(GOOD, 100.0 + 0.1 * k)
        d2.on_follow(follow(), 100.0 + 0.1 * k)
    assert d2.tick(101.0).state == 'WAITING'


def test_odometry_bounds_the_exit():
    from nav_msgs.msg import Odometry

    d = RowStateMachineDriver(RowStateMachineParams(exit_past_end=0.0, exit_distance=1.0, exit_duration=60.0,
                                                    row_timeout=5.0))
    run(d, 0.0, 1.0)
    eor = RowDetection.from_points(250.0, 204.0, 270.0, 511.0, confidence=0.7, shifts=2)
    eor.eor_filtered, eor.eor_detected = 250.0, True
    for k in range(3):
        d.on_row(stamped(detection_to_msg(eor), 1.0 + 0.02 * k), 1.0 + 0.02 * k)
    assert d.tick(1.05).state == 'EXITING'
    odom = Odometry()
    t, x = 1.05, 0.0
    while d.tick(t).state == 'EXITING' and t < 10.0:
        odom.pose.pose.position.x = x
        d.on_odom(odom, t)
        d.on_row(stamped(BAD, t - 0.02), t)
        x += 2.0 * 0.05          # the wheels report 2 m/s: 1 m in 0.5 s
        t += 0.05
    assert d.tick(t).state == 'HALTED' and t - 1.05 == pytest.approx(0.5, abs=0.15)


def test_field_plan_parameters_reach_the_turn():
    from croprow_ros1.control.params import TurnParams

    p = RowStateMachineParams(field_rows=6, row_step=-2, alternate_turns=False, row_spacing=0.75,
                              headland_depth=4.0, turn_type='pivot', robot_width=0.8,
                              acquire_distance=2.0, entry_max_lateral=0.06)
    assert p.machine_params().turn == TurnParams(
        rows=6, row_step=-2, alternate=False, row_spacing=0.75, headland_depth=4.0,
        turn_type='pivot', body_width=0.8, acquire_distance=2.0, entry_max_lateral=0.06)
    with pytest.raises(ValueError, match=r'^~row_step must not be 0'):
        RowStateMachineParams(row_step=0)
    with pytest.raises(ValueError, match=r'^~turn_type must be one of'):
        RowStateMachineParams(turn_type='k-turn')
    with pytest.raises(ValueError, match=r'^~field_rows '):
        RowStateMachineParams(field_rows=0)


def test_headland_turn_from_odometry_and_the_detector_reset_signal():
    from nav_msgs.msg import Odometry

    d = RowStateMachineDriver(RowStateMachineParams(exit_past_end=0.0, field_rows=2, exit_distance=1.0,
                                                    row_timeout=5.0, headland_depth=4.0))
    odom = Odometry()
    odom.pose.pose.orientation.w = 1.0
    # the robot drives along odometry x on the row (the row under it, straight ahead: the line
    # exit's row line is odometry's x axis)
    on_row = detection_to_msg(RowDetection.from_points(256.0, 0.0, 256.0, 511.0, confidence=0.7))
    t = 0.0
    while t < 1.0:
        odom.pose.pose.position.x = 0.5 * t
        d.on_odom(odom, t)
        d.on_row(stamped(on_row, t - 0.02), t)
        d.on_follow(follow(omega=0.0), t)
        d.tick(t)
        t += 0.05
    eor = RowDetection.from_points(250.0, 204.0, 270.0, 511.0, confidence=0.7, shifts=2)
    eor.eor_filtered, eor.eor_detected = 250.0, True
    for _ in range(3):
        d.on_row(stamped(detection_to_msg(eor), t - 0.02), t)
        t += 0.02
    assert d.tick(t).state == 'EXITING'
    assert not d.detector_reset_due()
    x = 0.5 * t
    while d.tick(t).state == 'EXITING' and t < 10.0:
        x += 0.5 * 0.05
        odom.pose.pose.position.x = x
        d.on_odom(odom, t)
        d.on_row(stamped(BAD, t - 0.02), t)
        t += 0.05
    tick = d.tick(t)
    assert tick.state == 'TURNING' and 'u turn left' in tick.reason
    assert d.detector_reset_due() and not d.detector_reset_due()   # once per turn
    # 1 m of exit leaves base_link 0.5 m before the row's end (row_end_ahead 1.5 m), which may
    # lie up to 0.5 m further on (row_end_uncertainty): the turn first drives straight on to
    # its turn point, 0.5 + 0.5 + 0.1 (margin) + 0.42 (rear tyre's edge) m on, clear of the rows
    assert 'turn point +1.52' in tick.reason
    assert tick.v > 0.0 and tick.omega == pytest.approx(0.0, abs=0.05)
    # the turn on odometry (the commands integrated) up to its end: the re-acquisition resets
    # the detector once more (the track may hold a row the last arc swept across)
    x, y, yaw = x, 0.0, 0.0
    while tick.state == 'TURNING' and t < 40.0:
        x += tick.v * 0.05 * math.cos(yaw)
        y += tick.v * 0.05 * math.sin(yaw)
        yaw += tick.omega * 0.05
        odom.pose.pose.position.x, odom.pose.pose.position.y = x, y
        odom.pose.pose.orientation.z, odom.pose.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        d.on_odom(odom, t)
        d.on_row(stamped(BAD, t - 0.02), t)
        t += 0.05
        tick = d.tick(t)
        if tick.state == 'ACQUIRING':
            break
        assert not d.detector_reset_due()          # once per turn
    assert tick.state == 'ACQUIRING', tick.reason
    assert d.detector_reset_due() and not d.detector_reset_due()
    d.reset(t)                                   # ~reset: the count starts again, no signal
    assert not d.detector_reset_due()
