"""Closed-loop convergence of both laws and the row's end, in the unicycle + camera simulator.

Claims (also printed by ``croprow simulate``): from 25 starts over lateral
+-0.2 m x heading +-20 deg, at 0.5 m/s, 15 Hz with one frame of latency, both laws settle to
|heading| < 1 deg and |lateral| < 2 cm within 8 s and stay there, with a lateral overshoot below
1 cm and at most one zero crossing of the lateral offset and of the heading (no oscillation).
"""

import math

import numpy as np
import pytest

from croprow_ros1.control import RowState, RowStateMachine, StateMachineParams
from croprow_ros1.sim import geometric_loop as sim

SETTLE_BOUND_S = 8.0
OVERSHOOT_BOUND_M = 0.01


@pytest.fixture
def controller(need_visp):
    """``controller(law)``: the closed-loop controller of ``law`` (IBVS needs the ViSP module)."""
    def make(law):
        need_visp(law)
        return sim.make_controller(law)
    return make


@pytest.mark.parametrize("law", ["p", "ibvs"])
def test_converges_from_every_start_without_oscillation(law, controller):
    ctrl = controller(law)
    cfg = sim.SimConfig(duration=15.0)
    for d0, psi0 in sim.grid_initial_conditions():
        tr = sim.run(ctrl, d0, psi0, cfg)
        ts = sim.settling_time(tr)
        assert ts <= SETTLE_BOUND_S, (law, d0, psi0, ts)
        assert abs(tr.y[-1]) < 0.005 and abs(tr.yaw[-1]) < math.radians(0.2)
        assert sim.overshoot(tr.y) < OVERSHOOT_BOUND_M, (law, d0, psi0)
        assert sim.zero_crossings(tr.y, 0.005) <= 1
        assert sim.zero_crossings(tr.yaw, math.radians(0.5)) <= 1
        assert np.all(np.abs(tr.omega) <= 2.0) and np.all(np.isfinite(tr.omega))


@pytest.mark.parametrize("law", ["p", "ibvs"])
def test_random_starts_with_noise(law, controller):
    ctrl = controller(law)
    rng = np.random.default_rng(7)
    for i in range(6):
        d0, psi0 = rng.uniform(-0.2, 0.2), math.radians(rng.uniform(-20, 20))
        tr = sim.run(ctrl, d0, psi0, sim.SimConfig(noise_px=2.0, duration=15.0, seed=i))
        tail = slice(-30, None)
        assert np.max(np.abs(tr.y[tail])) < 0.02 and np.max(np.abs(tr.yaw[tail])) < math.radians(1)


def test_unstable_gain_sign_would_be_caught():
    """The assertions above can fail: a P law with the wrong sign diverges in the simulator."""
    from croprow_ros1.control import PaperPController, PLawParams

    ctrl = PaperPController(PLawParams())
    wrong = lambda det: (lambda t: type(t)(t.v, -t.omega))(ctrl(det))  # noqa: E731
    tr = sim.run(wrong, 0.1, 0.0, sim.SimConfig(duration=6.0))
    assert sim.settling_time(tr) == math.inf


@pytest.mark.parametrize("law", ["p", "ibvs"])
def test_row_end_exit_and_halt(law, controller):
    ctrl = controller(law)
    cfg = sim.SimConfig(row_length=6.0, duration=40.0)
    # the paper's manoeuvre (omega_EOR = the last follow command) on noise-free detections
    sm = RowStateMachine(StateMachineParams(rate_hz=cfg.rate_hz, eor_omega_window=0.0), controller=ctrl)
    tr = sim.run(ctrl, 0.1, math.radians(15.0), cfg, state_machine=sm)
    states = [t.target for t in sm.transitions]
    assert states == [RowState.FOLLOWING, RowState.EXITING, RowState.HALTED]
    t_exit, t_halt = (t.time for t in list(sm.transitions)[1:])
    # the exit is bounded by distance (3 m, v*t without odometry): 6 s at 0.5 m/s, not T_e
    assert t_halt - t_exit == pytest.approx(3.0 / 0.5, abs=1.5 / cfg.rate_hz)
    assert sm.exit_distance == pytest.approx(3.0, abs=0.5 / cfg.rate_hz)
    i_exit = tr.state.index("EXITING")
    # the exit starts before the row's end, with the end 1.5-2.5 m ahead of base_link
    assert 1.5 < 6.0 - tr.x[i_exit] < 2.5
    # halted with zero twist 3 m further, past the row's end, near the row line: the
    # open-loop exit integrates omega_EOR, here the small residual of a 6 m row's convergence
    assert tr.state[-1] == "HALTED" and tr.v[-1] == 0.0 and tr.omega[-1] == 0.0
    assert 0.5 < tr.x[-1] - 6.0 < 1.5
    print(law, f"halt: lateral {tr.y[-1]:.3f} m heading {math.degrees(tr.yaw[-1]):.2f} deg")
    assert abs(tr.y[-1]) < 0.2 and abs(math.degrees(tr.yaw[-1])) < 2.0
    # v unchanged during the exit, omega = omega_EOR exp(-lambda t) (applied one frame late)
    ex = [i for i, s in enumerate(tr.state) if s == "EXITING"][1:]
    w_eor = sm.exit_start_command.omega
    expected = w_eor * np.exp(-0.01 * (tr.t[ex] - tr.t[ex[0]]))
    np.testing.assert_allclose(tr.v[ex], 0.5)
    np.testing.assert_allclose(tr.omega[ex], expected, atol=1e-12)


@pytest.mark.parametrize("law", ["p", "ibvs"])
def test_averaged_exit_command_beats_the_last_command_under_noise(law, controller):
    """The default omega_EOR (mean over 1 s) leaves the row straighter than the paper's last command."""
    ctrl = controller(law)
    finals = {}
    for window in (0.0, 1.0):
        errs = []
        for seed in range(6):
            cfg = sim.SimConfig(row_length=6.0, duration=40.0, noise_px=2.0, seed=seed)
            sm = RowStateMachine(StateMachineParams(rate_hz=cfg.rate_hz, eor_omega_window=window),
                                 controller=ctrl)
            tr = sim.run(ctrl, 0.05, math.radians(10.0 * (seed % 3 - 1)), cfg, state_machine=sm)
            assert tr.state[-1] == "HALTED"
            errs.append(abs(tr.y[-1]))
        finals[window] = float(np.mean(errs))
    assert finals[1.0] < finals[0.0]
    assert finals[1.0] < 0.5


def test_law_names_are_one_set_with_the_older_plaw_accepted():
    from croprow_ros1.control import law_name

    assert [law_name(x) for x in ("ibvs", "p", "plaw")] == ["ibvs", "p", "p"]
    with pytest.raises(ValueError, match="law must be one of"):
        law_name("pid")
