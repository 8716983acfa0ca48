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


def test_a_row_nearer_base_link_is_the_robots_own_and_passes():
    # a start that converged onto the neighbour first (the tracker on it for 3 s), then the row
    # under the robot: not a jump away from the robot, followed
    sm = machine()
    drive(sm, lambda t: 0.45, 0.0, 3.0)
    drive(sm, lambda t: 0.0, 3.0, 5.0)
    assert sm.state == RowState.FOLLOWING
    assert not any(tr.target == RowState.SAFE_STOP for tr in sm.transitions)


def test_the_rows_own_motion_passes_once_armed():
    # armed: the row drifts 0.3 m over 3 s under the robot (a slow bend of the detected line,
    # the robot converging), 5 mm per frame: never a jump
    sm = machine()
    drive(sm, lambda t: 0.0, 0.0, 2.0)
    drive(sm, lambda t: 0.1 * (t - 2.0), 2.0, 5.0)
    assert sm.state == RowState.FOLLOWING


def test_the_controller_nodes_twist_for_a_rejected_row_is_not_followed():
    # the node: no in-process controller, controller_node's cmd_vel_follow for every valid row
    # (the neighbour too): after a rejected row the last good row's twist is held, then zero
    sm = RowStateMachine(StateMachineParams(rate_hz=20.0))
    t = 0.0
    while t < 3.0:
        sm.on_odom(0.5 * t, 0.0, t, yaw=0.0)
        sm.on_row(seen((0.5 * t, 0.0, 0.0), 0.0), t)
        sm.on_follow(0.5, 0.01, t + 0.001)
        t += 0.05
    assert sm.state == RowState.FOLLOWING
    sm.on_row(seen((1.5, 0.0, 0.0), -0.45), t)
    sm.on_follow(0.5, -0.6, t + 0.001)  # towards the neighbour
    assert sm.command(t + 0.01) == Twist(0.5, 0.01)
    # a good row again: its twist is followed
    sm.on_row(seen((1.5, 0.0, 0.0), 0.0), t + 0.05)
    sm.on_follow(0.5, 0.02, t + 0.051)
    assert sm.command(t + 0.06) == Twist(0.5, 0.02)


def test_after_a_false_end_the_rows_are_judged_anew():
    # the exit moved the robot 0.3 m sideways before full rows aborted it as a false end: the
    # same row, now 0.3 m off base_link, is followed (judged against rows after the abort)
    from test_exit_line import follow_to_end
    sm = RowStateMachine(StateMachineParams(rate_hz=20.0, exit_confirm_frames=1),
                         controller=lambda det: Twist(0.5, 0.0))
    t = follow_to_end(sm, lambda x: 0.0, 2.0)
    assert sm.state == RowState.EXITING
    drive(sm, lambda s: 0.3, t + 0.05, t + 3.0)
    assert sm.state == RowState.FOLLOWING
    assert any("false end of row" in tr.reason for tr in sm.transitions)
    assert not any(tr.target == RowState.SAFE_STOP for tr in sm.transitions)
