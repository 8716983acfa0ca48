"""simulator_node's ROS-free core: parameters, pacing of frames, the cmd_vel watchdog, the true
row message."""

import math

import pytest

from croprow_ros1.nodes.simulator import SimulatorCore, SimulatorParams, true_row_msg
from croprow_ros1.params import ParamError


def test_params_validate():
    assert SimulatorParams().clock_rate == 100.0
    with pytest.raises(ParamError):
        SimulatorParams(real_time_factor=0.0)
    with pytest.raises(ParamError):
        SimulatorParams(start_heading_deg=90.0)


def test_core_frames_odom_and_cmd_timeout(tmp_path):
    sc = tmp_path / "s.yaml"
    sc.write_text("field: {rows: 3, row_length: 3.0, headland: 1.0}\n")
    core = SimulatorCore(SimulatorParams(scenario=str(sc), start_lateral=0.1))
    due = [core.step(0.01) for _ in range(100)]  # 1 s at 100 Hz, 15 Hz camera
    assert 14 <= sum(due) <= 16
    img, gt, (s, lat, _head) = core.frame()
    assert img.shape == (480, 640, 3) and gt is not None
    assert lat == pytest.approx(0.1, abs=1e-6) and s == pytest.approx(0.0, abs=1e-6)
    core.on_cmd(0.5, 0.0)
    for _ in range(20):
        core.step(0.01)
    assert core.robot.v > 0.05
    for _ in range(100):  # no further cmd_vel: stops after cmd_timeout (+ latency, braking)
        core.step(0.01)
    assert core.robot.stopped
    assert core.robot.odom[0] > 0.01  # it moved, and odometry saw it


def test_true_row_msg():
    from std_msgs.msg import Header

    from croprow_ros1.evaluation.ground_truth import GroundTruthRow

    gt = GroundTruthRow(heading_error_deg=0.0, bottom_x=256.0, top_x=256.0, a=0.0, b=256.0,
                        central_index=0)
    msg = true_row_msg(gt, Header())
    assert msg.valid and msg.bottom_x == pytest.approx(256.0)
    assert not true_row_msg(None, Header()).valid
    assert math.isnan(true_row_msg(None, Header()).bottom_x)


def test_lockstep_holds_until_the_frames_row_arrives():
    import threading
    import time

    from croprow_ros1.nodes.simulator import Lockstep

    ls = Lockstep(timeout=5.0)
    assert ls.wait()                                  # nothing awaited: no hold
    ls.frame_sent(1.0)
    ls.row_received(0.9)                              # an older frame's row does not release
    t = threading.Timer(0.2, ls.row_received, args=(1.0,))
    t0 = time.monotonic()
    t.start()
    assert ls.wait()
    held = time.monotonic() - t0
    assert 0.15 <= held < 4.0 and ls.timeouts == 0
    ls.frame_sent(2.0)
    ls.row_received(2.5)                              # a later frame's row releases too
    assert ls.wait() and ls.timeouts == 0


def test_lockstep_gives_up_after_its_timeout():
    import time

    from croprow_ros1.nodes.simulator import Lockstep

    ls = Lockstep(timeout=0.1)
    ls.frame_sent(1.0)
    t0 = time.monotonic()
    assert not ls.wait()
    assert time.monotonic() - t0 >= 0.09 and ls.timeouts == 1
    assert ls.wait()                                  # the timed-out frame is no longer awaited
