"""Ideal-detection closed loop (no images): a unicycle following a straight row through the camera model.

The row is the ground line y = 0 from x = 0 to ``row_length`` (world frame, metres); the robot
starts at (0, d0) with heading psi0. Every frame the row is projected through the pinhole camera
(mounting and scan-space intrinsics) and cut at the anchor ROI's top edge and the image bottom to
give A and P_r, as the triangle scan reports them, with optional pixel noise. Near the row's end
the anchor ROI shifts (n = 1, 2) and the end's image row is reported as ``eor_raw`` and filtered
by ``croprow_ros1.perception.eor.EndOfRowFilter``. Commands are applied with a delay of ``delay_frames``
frames and integrated exactly (constant-twist arcs).

``croprow simulate`` (``python -m croprow_ros1.sim.geometric_loop``) prints docs/control.md's table.
"""

from __future__ import annotations

import argparse
import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .. import SCAN_SIZE
from ..control import law_name
from ..control.geometry import camera_points, project, row_line_pixels
from ..control.kinematics import arc_step
from ..control.params import CameraIntrinsics, CameraMounting, IbvsParams, PLawParams, StateMachineParams
from ..control.plaw import PaperPController
from ..control.state_machine import RowState, RowStateMachine
from ..control.twist import Twist
from ..perception.detection import RowDetection
from ..perception.eor import EndOfRowFilter

ANCHOR_BAND = 0.2 * SCAN_SIZE  # h [px]


@dataclass
class SimConfig:
    rate_hz: float = 15.0            # [Hz] camera and control rate
    delay_frames: int = 1            # [frames] command latency
    noise_px: float = 0.0            # [px] std of the Gaussian noise on A.x, P_r.x and EOR
    row_length: float = math.inf     # [m] the row ends at x = row_length
    duration: float = 20.0           # [s] simulated time (stops earlier once HALTED)
    camera: CameraIntrinsics = field(default_factory=CameraIntrinsics.d435i_640x480)
    mounting: CameraMounting = field(default_factory=CameraMounting)
    seed: int = 0


@dataclass
class Trace:
    t: np.ndarray          # [s]
    x: np.ndarray          # [m] along the row
    y: np.ndarray          # [m] lateral offset from the row (left positive)
    yaw: np.ndarray        # [rad] heading relative to the row
    v: np.ndarray          # [m/s] applied
    omega: np.ndarray      # [rad/s] applied
    state: list            # state machine state per frame ("" without one)


def synth_detection(pose, cfg: SimConfig, rng: np.random.Generator | None = None
                    ) -> RowDetection:
    """What an ideal triangle scan reports for the row seen from ``pose`` (x, y, yaw)."""
    cam, mount, h = cfg.camera, cfg.mounting, ANCHOR_BAND
    bottom = float(cam.height - 1)
    noise = (lambda: rng.normal(0.0, cfg.noise_px)) if (rng is not None and cfg.noise_px > 0) \
        else (lambda: 0.0)
    shifts, eor_raw = 0, math.nan
    if math.isfinite(cfg.row_length):
        end_c = camera_points(pose, np.array([[cfg.row_length, 0.0]]), mount)[0]
        v_end = project(end_c[None, :], cam)[0, 1] if end_c[2] > 1e-3 else math.inf
        if v_end >= bottom:  # the row's end has passed under the image: nothing to see
            return RowDetection.invalid(shifts=2)
        if v_end > 0.0:
            # the anchor band n finds the row while the row covers half of it
            shifts = max(0, math.ceil((v_end - 0.5 * h) / h))
            eor_raw = v_end + noise()
        if shifts > 2:
            det = RowDetection.invalid(shifts=2)
            det.eor_raw = eor_raw
            return det
    seg = row_line_pixels(pose, 0.0, mount, cam, shifts * h, bottom)
    if seg is None:
        return RowDetection.invalid(shifts=shifts)
    ax, ay, bx, by = seg
    det = RowDetection.from_points(ax + noise(), ay, bx + noise(), by, shifts=shifts,
                                   confidence=1.0)
    det.eor_raw = eor_raw
    return det


def run(controller: Callable[[RowDetection], Twist], d0: float, psi0: float,
        cfg: SimConfig | None = None, state_machine: RowStateMachine | None = None) -> Trace:
    """Closed loop from lateral offset ``d0`` [m] and heading ``psi0`` [rad].

    Without ``state_machine`` the controller's twist is applied directly (invalid rows give
    zero); with it, the machine (built around ``controller``) decides, at the camera rate.
    """
    cfg = cfg or SimConfig()
    rng = np.random.default_rng(cfg.seed)
    eor = EndOfRowFilter()
    dt = 1.0 / cfg.rate_hz
    pose = (0.0, float(d0), float(psi0))
    queue: deque[Twist] = deque([Twist(0.0, 0.0)] * cfg.delay_frames)
    rows: dict[str, list] = {k: [] for k in ("t", "x", "y", "yaw", "v", "omega", "state")}
    for k in range(round(cfg.duration * cfg.rate_hz) + 1):
        t = k * dt
        det = eor.update(synth_detection(pose, cfg, rng))
        if state_machine is None:
            cmd, state = controller(det), ""
        else:
            state_machine.on_row(det, t)
            cmd, state = state_machine.command(t), state_machine.state.value
        queue.append(cmd)
        applied = queue.popleft()
        for key, val in zip(("t", "x", "y", "yaw", "v", "omega", "state"),
                            (t, *pose, applied.v, applied.omega, state)):
            rows[key].append(val)
        if state == RowState.HALTED.value and applied.v == 0.0 and applied.omega == 0.0:
            break
        pose = arc_step(pose, applied.v, applied.omega, dt)
    return Trace(*(np.asarray(rows[k]) for k in ("t", "x", "y", "yaw", "v", "omega")),
                 rows["state"])


def settling_time(tr: Trace, heading_tol: float = math.radians(1.0),
                  lateral_tol: float = 0.02) -> float:
    """First time [s] after which |heading| < heading_tol and |lateral| < lateral_tol for the
    rest of the trace (inf when it never settles)."""
    bad = (np.abs(tr.yaw) >= heading_tol) | (np.abs(tr.y) >= lateral_tol)
    if bad[-1]:
        return math.inf
    idx = np.flatnonzero(bad)
    return 0.0 if idx.size == 0 else float(tr.t[idx[-1] + 1])


def overshoot(signal: np.ndarray) -> float:
    """Largest excursion past zero after the signal's peak (>= 0, same unit as the signal)."""
    i = int(np.argmax(np.abs(signal)))
    s = math.copysign(1.0, signal[i]) if signal[i] != 0 else 1.0
    return float(max(0.0, np.max(-s * signal[i:])))


def zero_crossings(signal: np.ndarray, deadband: float) -> int:
    """Sign changes of ``signal`` outside +-deadband."""
    s = np.sign(signal[np.abs(signal) > deadband])
    return int(np.count_nonzero(s[1:] != s[:-1]))


def make_controller(law: str, v: float = 0.5, camera: CameraIntrinsics | None = None,
                    mounting: CameraMounting | None = None):
    """'p' (the paper's law; 'plaw' accepted) or 'ibvs' (ViSP) with default gains."""
    law = law_name(law)
    if law == "p":
        return PaperPController(PLawParams(v=v))
    if law == "ibvs":
        from ..control.ibvs import IbvsController  # lazy: the ViSP extension is needed only for this law

        return IbvsController(IbvsParams(v=v, camera=camera or CameraIntrinsics.d435i_640x480(),
                                         mounting=mounting or CameraMounting()))
    raise AssertionError(law)  # law_name() admits only the two laws above


def grid_initial_conditions() -> list[tuple[float, float]]:
    """25 initial (lateral [m], heading [rad]) pairs over +-0.2 m x +-20 deg."""
    return [(d, math.radians(a)) for d in (-0.2, -0.1, 0.0, 0.1, 0.2)
            for a in (-20.0, -10.0, 0.0, 10.0, 20.0)]


def convergence_table(law: str, cfg: SimConfig) -> dict:
    ctrl = make_controller(law, camera=cfg.camera, mounting=cfg.mounting)
    ts, ov_y, cross, cross_yaw, w_max, final_y, final_yaw = [], [], [], [], [], [], []
    for d0, psi0 in grid_initial_conditions():
        tr = run(ctrl, d0, psi0, cfg)
        ts.append(settling_time(tr))
        ov_y.append(overshoot(tr.y))
        cross.append(zero_crossings(tr.y, 0.005))
        cross_yaw.append(zero_crossings(tr.yaw, math.radians(0.5)))
        w_max.append(float(np.max(np.abs(tr.omega))))
        n_tail = max(1, int(cfg.rate_hz * 2))
        final_y.append(float(np.sqrt(np.mean(tr.y[-n_tail:] ** 2))))
        final_yaw.append(float(np.sqrt(np.mean(tr.yaw[-n_tail:] ** 2))))
    ts = np.asarray(ts)
    return {"law": law, "trials": len(ts), "settle_mean_s": float(np.mean(ts)),
            "settle_max_s": float(np.max(ts)), "overshoot_lat_cm": 100 * max(ov_y),
            "crossings_lat_max": max(cross), "crossings_head_max": max(cross_yaw),
            "omega_max": max(w_max), "tail_rms_lat_cm": 100 * max(final_y),
            "tail_rms_head_deg": math.degrees(max(final_yaw))}


def exit_trials(law: str, cfg: SimConfig, trials: int = 20, omega_window: float = 0.0) -> dict:
    """The paper's exit experiment: start at a row's start with a random heading in +-20 deg,
    follow, exit at the end, halt; the heading and lateral offset from the row line at the halt."""
    rng = np.random.default_rng(cfg.seed)
    heads, lats, travelled, states = [], [], [], []
    for i in range(trials):
        c = SimConfig(**{**cfg.__dict__, "seed": cfg.seed + i})
        ctrl = make_controller(law, camera=c.camera, mounting=c.mounting)
        sm = RowStateMachine(StateMachineParams(rate_hz=c.rate_hz, eor_omega_window=omega_window),
                             controller=ctrl)
        tr = run(ctrl, 0.0, math.radians(rng.uniform(-20.0, 20.0)), c, state_machine=sm)
        heads.append(abs(math.degrees(tr.yaw[-1])))
        lats.append(abs(100 * tr.y[-1]))
        travelled.append(float(tr.x[-1] - c.row_length))
        states.append(tr.state[-1])
    return {"law": law, "window_s": omega_window, "trials": trials,
            "halted": states.count(RowState.HALTED.value),
            "head_mean_deg": float(np.mean(heads)), "head_max_deg": float(np.max(heads)),
            "lat_mean_cm": float(np.mean(lats)), "lat_max_cm": float(np.max(lats)),
            "past_row_end_m": float(np.mean(travelled))}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--laws", default="p,ibvs")
    ap.add_argument("--rate", type=float, default=15.0, help="camera/control rate [Hz]")
    ap.add_argument("--delay", type=int, default=1, help="command latency [frames]")
    ap.add_argument("--noise", type=float, default=2.0, help="pixel noise for the exit runs [px]")
    ap.add_argument("--row-length", type=float, default=6.0, help="row length of the exit runs [m]")
    args = ap.parse_args(argv)
    laws = [s.strip() for s in args.laws.split(",") if s.strip()]
    base = SimConfig(rate_hz=args.rate, delay_frames=args.delay, duration=20.0)
    print(f"Convergence: 25 starts, lateral +-0.2 m x heading +-20 deg, v = 0.5 m/s, "
          f"{args.rate:g} Hz, {args.delay} frame delay, no noise, 20 s;"
          " settled: |heading| < 1 deg and |lateral| < 2 cm from then on")
    cols = ["law", "settle_mean_s", "settle_max_s", "overshoot_lat_cm", "crossings_lat_max",
            "crossings_head_max", "omega_max", "tail_rms_lat_cm", "tail_rms_head_deg"]
    print(" | ".join(cols))
    for law in laws:
        r = convergence_table(law, base)
        print(" | ".join(f"{r[c]:.3g}" if isinstance(r[c], float) else str(r[c]) for c in cols))
    noisy = SimConfig(rate_hz=args.rate, delay_frames=args.delay, noise_px=args.noise,
                      duration=20.0)
    print(f"\nSame with {args.noise:g} px noise on A.x and P_r.x:")
    print(" | ".join(cols))
    for law in laws:
        r = convergence_table(law, noisy)
        print(" | ".join(f"{r[c]:.3g}" if isinstance(r[c], float) else str(r[c]) for c in cols))
    ex = SimConfig(rate_hz=args.rate, delay_frames=args.delay, noise_px=args.noise,
                   row_length=args.row_length, duration=60.0)
    print(f"\nExit: 20 rows of {args.row_length:g} m, heading0 in +-20 deg,"
          " state machine FOLLOWING -> EXITING (lambda 0.01 /s) -> HALTED after 20 s:")
    print("(window_s: omega_EOR = mean follow omega over the last window_s; 0 = the paper's last"
          " command)")
    cols = ["law", "window_s", "trials", "halted", "head_mean_deg", "head_max_deg",
            "lat_mean_cm", "lat_max_cm", "past_row_end_m"]
    print(" | ".join(cols))
    for noise in (0.0, args.noise):
        ex.noise_px = noise
        print(f"noise {noise:g} px:")
        for law in laws:
            for window in (0.0, 1.0):
                r = exit_trials(law, ex, omega_window=window)
                print(" | ".join(f"{r[c]:.3g}" if isinstance(r[c], float) else str(r[c])
                                 for c in cols))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
