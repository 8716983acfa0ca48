"""The closed loop in the simulator: render -> perception -> controller -> state machine -> robot.

Perception ``unet`` runs the shipped model through ``RowPerception.process`` (the segmentation
node's and the row detector node's code path: segmentation, triangle scan, EOR filter);
``oracle`` runs the same scan and EOR filter on the true label mask, which separates control from
perception. The controller and the row-end state machine are the nodes' library classes.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ..control import LAWS
from ..control.geometry import ground_distance_of_row
from ..control.params import (
    CameraIntrinsics,
    IbvsParams,
    PLawParams,
    RobotLimits,
    StateMachineParams,
)
from ..control.plaw import PaperPController
from ..control.state_machine import RowState, RowStateMachine
from ..evaluation.metric import P_MAX_FIXED, THETA_MAX_FIXED
from ..perception.pipeline import PerceptionConfig, RowPerception
from ..perception.scan import SHIFTS_ALL_FAILED, ScanParams, triangle_scan
from .field import Field
from .render import Camera, Renderer
from .robot import Robot
from .scenario import Scenario

PERCEPTIONS = ("unet", "oracle")
#: a trial whose robot never left WAITING (no row acquired) for this long is over [s]
ACQUIRE_TIMEOUT = 10.0


def make_perception(kind: str, threads: int = 1, model: str | None = None):
    """The RowPerception of ``kind`` (``oracle``: no network, the scan reads true masks)."""
    if kind not in PERCEPTIONS:
        raise ValueError(f"perception must be one of {PERCEPTIONS}, got {kind!r}")
    if kind == "unet":
        return RowPerception(PerceptionConfig(detector="unet", model=model, threads=threads))
    return RowPerception(PerceptionConfig(detector="mask"))  # the true mask via process_mask


def make_controller(law: str, v: float, camera: Camera, limits: RobotLimits | None = None):
    limits = limits or RobotLimits()
    if law == "p":
        return PaperPController(PLawParams(v=v, limits=limits))
    if law == "ibvs":
        from ..control.ibvs import IbvsController  # lazy: the ViSP extension, law ibvs only

        return IbvsController(IbvsParams(v=v, camera=camera.scan_intrinsics,
                                         mounting=camera.mounting, limits=limits))
    raise ValueError(f"law must be one of {LAWS}, got {law!r}")


@dataclass
class Frame:
    t: float
    pose: tuple
    s: float               # [m] along the central row
    lateral: float         # [m] from the nearest row (or its line beyond the end), left +
    heading: float         # [rad] to the row
    state: str
    valid: bool
    dtheta: float          # [deg] |detected - true| (nan: no detection)
    dp: float              # [px]
    has_truth: bool
    cmd: tuple
    row: int = 0           # index of the nearest row (Field.central: the start row)
    eor: bool = False      # the row's end in the exit band (the state machine's eor_in_band)


class ExitDecomposition(NamedTuple):
    """Where an exit's displacement after the halt comes from [m, rad; left +], judged in the
    true frame: the exit line (the state machine's row line, placed in the true frame by the
    odometry-to-true transform at the exit's start) against the true row line at the halt's
    place (``line_offset``, ``line_heading``: the fit's error), and what the robot adds to it
    (``final - line_offset`` = ``tracking``, its offset from the line on odometry, plus
    ``drift``, the odometry's drift during the exit)."""

    start_to_end: float    # [m] row length left at the exit's start
    start_lateral: float   # robot's true offset at the exit's start
    start_heading: float
    line_offset: float     # the exit line's offset from the true row line at the halt
    line_heading: float    # its heading error there
    curvature: float       # the exit line's bend [1/m] (0: straight)
    tracking: float        # the robot's offset from the exit line at the halt, on odometry
    drift: float           # the odometry's drift during the exit (the rest)
    final: float           # the robot's true offset after the halt


def _to_frame(ref_a, ref_b, x: float, y: float, yaw: float) -> tuple[float, float, float]:
    """A pose given in the frame of pose ``ref_b`` taken to the frame of ``ref_a`` (the same
    physical pose seen in two frames, e.g. true and odometry)."""
    dth = ref_a[2] - ref_b[2]
    dx, dy = x - ref_b[0], y - ref_b[1]
    c, s = math.cos(dth), math.sin(dth)
    return ref_a[0] + c * dx - s * dy, ref_a[1] + s * dx + c * dy, yaw + dth


@dataclass
class TrialResult:
    frames: list[Frame] = field(default_factory=list)
    final_state: str = ""
    halted: bool = False
    render_s: float = 0.0
    renders: int = 0
    start: tuple = ()
    images: list = field(default_factory=list)
    transitions: list = field(default_factory=list)
    #: at the exit's start: (true pose, odometry pose, the state machine's exit line or None)
    exit_start: tuple | None = None
    exit: ExitDecomposition | None = None  # where the exit's displacement came from


def row_line_offsets(fld: Field, pose) -> tuple[float, float, float]:
    """(s, lateral, heading) against the central row, or beyond its end against its tangent
    line at the end (the row line the exit is judged against)."""
    s, lat, head = fld.pose_in_row(pose)
    L = fld.cfg.row_length
    if s <= L or fld.straight:
        return s, lat, head
    (px, py), phi = fld.row_point(L, 0.0), L / fld.R
    dx, dy = pose[0] - px, pose[1] - py
    along = dx * math.cos(phi) + dy * math.sin(phi)
    lat = -dx * math.sin(phi) + dy * math.cos(phi)
    head = math.atan2(math.sin(pose[2] - phi), math.cos(pose[2] - phi))
    return L + along, lat, head


def _rows_ended(label) -> bool:
    """True when no anchor band of the true label holds a row (the rows end in view)."""
    return triangle_scan(label, ScanParams(fallback_anchor=None)).shifts == SHIFTS_ALL_FAILED


def run_trial(scenario: Scenario, seed: int, perception, kind: str = "unet", law: str = "ibvs",
              mode: str = "servo", sm_params: StateMachineParams | None = None,
              keep_images: int = 0, start: tuple | None = None) -> TrialResult:
    """One trial in a new field (seeded): ``servo`` stops when the exit starts (or the row's end
    comes under the camera) and keeps the frames up to where the state machine stopped
    following the row: the frames of the exit's confirmation (the row's end in the exit band,
    ``exit_confirm_frames`` in a row, in which the state machine holds the follow twist while
    it confirms the end) belong to the exit, not to the servo; ``exit`` runs until the robot
    has halted."""
    rng = np.random.default_rng(seed)
    fld = Field(scenario.field, seed=seed)
    cam = Camera(scenario.camera)
    ren = Renderer(fld, cam, seed=seed)
    if start is None:
        lat = rng.uniform(*scenario.start.lateral)
        head = math.radians(rng.uniform(*scenario.start.heading_deg))
        start = (lat, head)
    pose0 = fld.start_pose(start[0], start[1], scenario.start.along)
    rc = scenario.robot
    robot = Robot(pose0, rc, seed=seed)
    limits = RobotLimits(max_v=rc.max_v, max_omega=rc.max_omega)
    ctrl = make_controller(law, rc.v, cam, limits)
    rate = scenario.camera.rate_hz
    smp = sm_params or StateMachineParams(rate_hz=max(10.0, rate), limits=limits)
    sm = RowStateMachine(smp, controller=ctrl, mounting=cam.mounting, camera=cam.scan_intrinsics)
    perception.reset()
    dt = 1.0 / rate
    res = TrialResult(start=start)
    L = scenario.field.row_length
    t_max = (L - scenario.start.along) / max(rc.v, 0.05) + (40.0 if mode == "exit" else 5.0)
    k = 0
    state = ""
    while k * dt <= t_max:
        t = k * dt
        pose = robot.pose
        t0 = time.perf_counter()
        img = ren.render(pose)
        res.render_s += time.perf_counter() - t0
        res.renders += 1
        if kind == "unet":
            mask, det = perception.process(img)
        else:
            mask = ren.label(pose)
            det = perception.process_mask(mask)
        gt = ren.true_row(pose)
        if gt is not None and det.shifts == SHIFTS_ALL_FAILED and _rows_ended(ren.label(pose)):
            gt = None  # the true rows end above every anchor band: no row to follow is right
        if hasattr(sm, "on_odom"):
            _feed_odom(sm, robot, t)
        sm.on_row(det, t)
        cmd = sm.command(t)
        robot.command(cmd.v, cmd.omega, t)
        s, lat, head = row_line_offsets(fld, pose)
        row, lat = fld.nearest_row(lat)
        if det.valid and gt is not None:
            dth = abs(det.heading_error_deg - gt.heading_error_deg)
            dp = abs(det.bottom_x - gt.bottom_x)
        else:
            dth = dp = math.nan
        prev, state = state, sm.state.value
        if state == RowState.EXITING.value and prev == RowState.FOLLOWING.value:
            # each exit started from FOLLOWING (one aborted by a false end of row is not the
            # exit driven: the last one is); a SAFE_STOP resumed into EXITING is the same exit
            res.exit_start = (pose, robot.odom, getattr(sm, "exit_line", None))
        res.frames.append(Frame(t, pose, s, lat, head, state, bool(det.valid), dth, dp,
                                gt is not None, (cmd.v, cmd.omega), row, sm.eor_in_band(det)))
        if keep_images and len(res.images) < keep_images:
            res.images.append((img, mask, det, gt))
        if mode == "servo" and state == RowState.EXITING.value:
            _drop_exit_confirmation(res)
            break
        if mode == "servo" and s > L - _bottom_distance(cam):
            break
        if t >= ACQUIRE_TIMEOUT and all(fr.state == RowState.WAITING.value for fr in res.frames[-3:]) \
                and not any(tr.target != RowState.WAITING for tr in sm.transitions):
            break  # never acquired a row: the robot stands still (safe), nothing more to see
        if state == RowState.HALTED.value and robot.stopped and cmd.v == 0.0 and cmd.omega == 0.0:
            res.halted = True
            break
        robot.step(dt)
        k += 1
    res.final_state = sm.state.value
    if mode == "exit":
        res.exit = exit_decomposition(res, fld, robot.odom)
    res.transitions = list(sm.transitions)
    return res


def exit_decomposition(res: TrialResult, fld: Field, odom_end) -> ExitDecomposition | None:
    """``ExitDecomposition`` of a trial that exited on a row line (None otherwise);
    ``odom_end``: the odometry pose at the halt."""
    if res.exit_start is None or res.exit_start[2] is None or not res.frames:
        return None
    true0, odom0, line = res.exit_start
    s0, lat0, head0 = row_line_offsets(fld, true0)
    end = res.frames[-1]
    # the true halt pose in the odometry frame of the exit's start: its offset from the line
    # there is the robot's offset from the line, had the odometry not drifted since
    along, e_true, _ = line.offset(*_to_frame(odom0, true0, *end.pose))
    _, e_odom, _ = line.offset(*odom_end)
    # the line's own point and direction level with the halt, in the true frame
    lx, ly, lh = line.pose_at(along)
    _, lat_l, head_l = row_line_offsets(fld, _to_frame(true0, odom0, lx, ly, lh))
    lat_l = fld.nearest_row(lat_l)[1]
    lat0 = fld.nearest_row(lat0)[1]
    return ExitDecomposition(fld.cfg.row_length - s0, lat0, head0,
                             lat_l, head_l, line.curvature, e_odom, e_true - e_odom, end.lateral)


def _drop_exit_confirmation(res: TrialResult) -> None:
    """A servo trial that ended with the exit's start: drop its last frames with the row's end
    in the exit band (the consecutive frames that confirmed the exit, the exit's first one
    included): from the first of them the state machine confirms the row's end instead of
    following the row (docs/sim.md "Experiments")."""
    n = len(res.frames)
    while n > 0 and res.frames[n - 1].eor:
        n -= 1
    del res.frames[n:]
    del res.images[n:]


def _feed_odom(sm, robot: Robot, t: float) -> None:
    x, y, yaw = robot.odom
    try:
        sm.on_odom(x, y, t, yaw=yaw)
    except TypeError:
        sm.on_odom(x, y, t)


def _bottom_distance(cam: Camera) -> float:
    """Ground distance ahead of base_link seen at the image bottom [m]."""
    return ground_distance_of_row(cam.height - 1.0, cam.mounting, _full_intrinsics(cam))


def _full_intrinsics(cam: Camera):
    c = cam.cfg
    return CameraIntrinsics(fx=c.fx, fy=c.fy, cx=c.cx, cy=c.cy, width=c.width, height=c.height)


def frame_eps(dtheta: np.ndarray, dp: np.ndarray, theta_max: float, p_max: float) -> np.ndarray:
    """Per-frame epsilon 1 - (dtheta/theta_max + dp/p_max)/2; a frame without a row scores 0."""
    fail = ~(np.isfinite(dtheta) & np.isfinite(dp))
    t = np.where(fail, theta_max, dtheta)
    p = np.where(fail, p_max, dp)
    tn = np.clip(t / theta_max, 0, 1) if theta_max > 0 else np.zeros_like(t)
    pn = np.clip(p / p_max, 0, 1) if p_max > 0 else np.zeros_like(p)
    return 1.0 - 0.5 * (tn + pn)


def run_bounds(trials: list[TrialResult]) -> tuple[float, float]:
    """The whole run's largest finite errors (eps_paper's bounds), fixed bounds as fallback."""
    th = [f.dtheta for tr in trials for f in tr.frames if f.has_truth and math.isfinite(f.dtheta)]
    dp = [f.dp for tr in trials for f in tr.frames if f.has_truth and math.isfinite(f.dp)]
    tmax = max(th) if th and max(th) > 0 else THETA_MAX_FIXED
    pmax = max(dp) if dp and max(dp) > 0 else P_MAX_FIXED
    return float(tmax), float(pmax)
