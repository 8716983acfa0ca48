"""The servo trial ends where the state machine stops following the row: the frames that
confirm the row's end (the end in the exit band, exit_confirm_frames in a row, the exit's first
frame included) belong to the exit, not to the servo experiment's scores."""

from croprow_ros1.sim.loop import Frame, TrialResult, _drop_exit_confirmation, make_perception, run_trial
from croprow_ros1.sim.scenario import scenario_from_dict

SHORT = scenario_from_dict({"field": {"rows": 3, "row_length": 4.0, "headland": 3.0},
                            "start": {"lateral": [0.05, 0.05], "heading_deg": [4.0, 4.0]}})


def frame(state: str, eor: bool) -> Frame:
    return Frame(0.0, (0.0, 0.0, 0.0), 0.0, 0.0, 0.0, state, True, 0.1, 1.0, True, (0.5, 0.0),
                 0, eor)


def test_the_trailing_confirmation_frames_are_dropped():
    res = TrialResult(frames=[frame("FOLLOWING", False), frame("FOLLOWING", True),
                              frame("FOLLOWING", False), frame("FOLLOWING", True),
                              frame("FOLLOWING", True), frame("EXITING", True)],
                      images=list(range(6)))
    _drop_exit_confirmation(res)
    # an end-of-row frame earlier (not part of the streak) stays: only the last streak goes
    assert [f.eor for f in res.frames] == [False, True, False]
    assert res.images == [0, 1, 2]


def test_servo_trial_stops_before_the_exits_confirmation(need_visp):
    need_visp("ibvs")
    per = make_perception("oracle")
    servo = run_trial(SHORT, 3, per, "oracle", "ibvs", "servo")
    full = run_trial(SHORT, 3, per, "oracle", "ibvs", "exit")
    states = [f.state for f in full.frames]
    k = states.index("EXITING")
    # the exit trial's frames before the exit: the last ones confirmed the row's end
    j = k
    while j > 0 and full.frames[j - 1].eor:
        j -= 1
    assert j < k and all(full.frames[i].eor for i in range(j, k + 1))
    assert len(servo.frames) == j                       # the servo trial ends right before them
    assert [f.t for f in servo.frames] == [f.t for f in full.frames[:j]]
    assert servo.frames[-1].state == "FOLLOWING" and not servo.frames[-1].eor
