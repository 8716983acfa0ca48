"""FOLLOWING a row, a row that lies a row spacing away is another row (row_jump_max): the robot
stops instead of turning across the crop onto it, and stays stopped until the followed row is
seen again or it is reset (held-out scenario: dusk, wet soil, 30 % gaps, shadows; the tracker
moved to the neighbour through a gap of the followed row and the robot turned 19 deg onto it)."""

import math

from test_exit_line import seen

from croprow_ros1.control import RowState, RowStateMachine, StateMachineParams, Twist


def drive(sm, row_y_at, t0, t1, dt=0.05, v=0.5):
    """Straight along y = 0 from t0 to t1 (odometry exact), seeing the ground line
    Y = row_y_at(t); returns the states seen."""
    states, t = [], t0
    while t < t1 - 1e-9:
        x = v * t
        sm.on_odom(x, 0.0, t, yaw=0.0)
        sm.on_row(seen((x, 0.0, 0.0), row_y_at(t)), t)
        sm.command(t)
        states.append(sm.state)
        t += dt
    return states


def machine(**kw):
    return RowStateMachine(StateMachineParams(rate_hz=20.0, **kw),
                           controller=lambda det: Twist(0.5, 0.0))


def test_a_row_a_spacing_away_stops_the_robot_and_does_not_resume_on_it():
    sm = machine()
    drive(sm, lambda t: 0.0, 0.0, 3.0)
    assert sm.state == RowState.FOLLOWING
    # the followed row lost in a gap: the scan takes the neighbour 0.45 m to the right
    states = drive(sm, lambda t: -0.45, 3.0, 4.0)
    assert sm.state == RowState.SAFE_STOP and RowState.SAFE_STOP in states[:8]
    assert "another row" in sm.reason and "0.45 m from the followed one" in sm.reason
    assert sm.command(4.0) == Twist(0.0, 0.0)
    # the neighbour for seconds: no "good rows again" on it
    drive(sm, lambda t: -0.45, 4.0, 7.0)
    assert sm.state == RowState.SAFE_STOP
    # the followed row seen again (the gap passed): following resumes
    drive(sm, lambda t: 0.01, 7.0, 7.5)
    assert sm.state == RowState.FOLLOWING
    # reset (an operator's decision): the neighbour is acquired as a new row
    sm.reset(7.5)
    drive(sm, lambda t: -0.45, 7.5, 9.0)
    assert sm.state == RowState.FOLLOWING


def test_the_rows_own_motion_passes_and_a_convergence_start_may_change_rows():
    sm = machine()
    # converging: the row drifts 2 cm per frame-pair under the robot, then a row change in
    # the first second (the start converges onto the row nearest the image centre)
    drive(sm, lambda t: 0.2 - 0.2 * min(1.0, t / 0.5) if t < 0.6 else 0.45, 0.0, 1.0)
    drive(sm, lambda t: 0.45 + 0.01 * math.sin(t), 1.0, 4.0)
    assert sm.state == RowState.FOLLOWING
    assert not any(tr.target == RowState.SAFE_STOP for tr in sm.transitions)


def test_row_jump_max_zero_is_off():
    sm = machine(row_jump_max=0.0)
    drive(sm, lambda t: 0.0, 0.0, 3.0)
    drive(sm, lambda t: -0.45, 3.0, 4.0)
    assert sm.state == RowState.FOLLOWING
