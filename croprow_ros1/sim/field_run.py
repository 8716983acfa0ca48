"""A whole field in the simulator: rows, exits, headland turns and re-acquisitions
(`croprow sim-eval field`).

The robot starts at the start of an outer row of the plan and drives a field plan of ``rows``
rows (``TurnParams``: the first turn's side from the sign of ``row_step``, alternating by
default: the serpentine) through the same ``RowStateMachine``, controllers and ``RowPerception``
as the nodes; the headland turns run on the simulated wheel odometry (drift included). The
simulated field has two rows more than the plan (one beyond each outer row), so that every row
of the plan has the neighbours of a real field.

Per trial: the rows completed (followed and exited), each turn's outcome (did the robot start
FOLLOWING again on the intended row, on another one, or not at all), the entry errors at the
first FOLLOWING frame of each new row against that row, the crop crossings (a wheel of the
footprint, ``RobotConfig`` length/width/track/wheel size, touching a crop-row centre line within
the rows, not in a headland) and the headland use (the farthest footprint point beyond the row
ends, against ``field.headland``).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..control.headland_turn import body_corners, wheel_corners
from ..control.params import RobotLimits, StateMachineParams, TurnParams
from ..control.state_machine import RowState, RowStateMachine
from .field import Field
from .loop import make_controller, make_perception
from .render import Camera, Renderer
from .robot import Robot
from .scenario import Scenario

#: start errors of the first row (the field experiment measures the turns, not the servo from
#: large start angles, docs/sim.md)
START_LATERAL = 0.05     # [m] uniform +-
START_HEADING_DEG = 5.0  # [deg] uniform +-
#: a trial stuck in SAFE_STOP (or WAITING) this long is over [s]
STUCK_TIMEOUT = 10.0


@dataclass
class FieldFrame:
    t: float
    pose: tuple
    state: str
    cmd: tuple
    row: int          # nearest row index
    lateral: float    # [m] from the nearest row line, left of the row's +x direction
    s: float          # [m] along the rows


@dataclass
class FieldTrial:
    frames: list[FieldFrame] = field(default_factory=list)
    transitions: list = field(default_factory=list)
    start_row: int = 0
    turns: list = field(default_factory=list)        # dicts, one per turn
    rows_completed: int = 0
    crossings: int = 0
    headland_max: float = 0.0                        # [m] farthest footprint point past the ends
    final_state: str = ""
    final_reason: str = ""
    renders: int = 0
    render_s: float = 0.0
    plans: list = field(default_factory=list)
    exit_starts: list = field(default_factory=list)  # base_link before the row's end [m]

    @property
    def end(self) -> dict:
        """Where the trial ended: the last frame's state, row (index in the field), distance
        along the rows and lateral offset from that row's line, and the rows completed."""
        if not self.frames:
            return {"state": self.final_state, "rows_completed": self.rows_completed}
        f = self.frames[-1]
        return {"state": self.final_state, "reason": self.final_reason, "row": f.row,
                "s_m": round(f.s, 2), "lateral_cm": round(100 * f.lateral, 1),
                "rows_completed": self.rows_completed}


def turn_params_for(scenario: Scenario, rows: int, row_step: int, alternate: bool = True,
                    **kw) -> TurnParams:
    """The turn parameters a user would set for this field: row spacing, headland depth and the
    robot's footprint from the scenario."""
    f, r = scenario.field, scenario.robot
    return TurnParams(rows=rows, row_step=row_step, alternate=alternate,
                      row_spacing=f.row_spacing, headland_depth=f.headland,
                      body_length=r.length, body_width=r.width, track_width=r.track_width,
                      wheel_base=r.wheel_base, wheel_width=r.wheel_width,
                      wheel_diameter=r.wheel_diameter, **kw)


def field_scenario(scenario: Scenario, rows: int, row_step: int) -> tuple[Scenario, int]:
    """The scenario with enough rows for the plan (two more than it covers) and the start row."""
    span = abs(row_step) * (rows - 1) if rows > 1 else 0
    n = max(scenario.field.rows, span + 3) if rows > 1 else scenario.field.rows
    # the plan's rows: with alternating turns the robot moves across by |row_step| each turn
    sc = scenario.with_field(rows=int(min(41, n)))
    if span + 3 > 41:
        raise ValueError(f"the plan needs {span + 3} rows, the simulator has at most 41")
    first = 1 if row_step > 0 else sc.field.rows - 2
    return sc, first


def _footprint_in_field(fld: Field, pose, tp: TurnParams):
    """(wheel corners (4, 4, 2) and body corners (4, 2)) in the field's (s, lateral) frame."""
    def to_field(pts):
        out = np.empty_like(pts)
        flat = pts.reshape(-1, 2)
        res = np.array([fld.row_frame(x, y)[:2] for x, y in flat])
        out.reshape(-1, 2)[:] = res
        return out
    return to_field(wheel_corners(pose, tp)), to_field(body_corners(pose, tp))


def wheel_row_contacts(fld: Field, pose, tp: TurnParams) -> np.ndarray:
    """(4 wheels, rows) bool: the wheel's ground rectangle touches the row's centre line within
    the rows (0 <= s <= row_length; the headlands are bare)."""
    wheels, _ = _footprint_in_field(fld, pose, tp)
    L = fld.cfg.row_length
    out = np.zeros((4, len(fld.offsets)), bool)
    for w in range(4):
        ws, wl = wheels[w, :, 0], wheels[w, :, 1]
        if ws.max() >= 0.0 and ws.min() <= L:
            out[w] = (wl.min() <= fld.offsets) & (wl.max() >= fld.offsets)
    return out


def run_field_trial(scenario: Scenario, seed: int, perception, kind: str = "unet",
                    law: str = "ibvs", rows: int = 6, row_step: int = 1, alternate: bool = True,
                    sm_params: StateMachineParams | None = None, t_max: float | None = None
                    ) -> FieldTrial:
    """One field run (seeded field and start): until HALTED, stuck or ``t_max``."""
    sc, start_row = field_scenario(scenario, rows, row_step)
    rng = np.random.default_rng(seed)
    fld = Field(sc.field, seed=seed)
    cam = Camera(sc.camera)
    ren = Renderer(fld, cam, seed=seed)
    lat0 = float(fld.offsets[start_row]) + rng.uniform(-START_LATERAL, START_LATERAL)
    head0 = math.radians(rng.uniform(-START_HEADING_DEG, START_HEADING_DEG))
    robot = Robot(fld.start_pose(lat0, head0, 0.0), sc.robot, seed=seed)
    rc = sc.robot
    limits = RobotLimits(max_v=rc.max_v, max_omega=rc.max_omega)
    ctrl = make_controller(law, rc.v, cam, limits)
    tp = turn_params_for(sc, rows, row_step, alternate)
    smp = sm_params or StateMachineParams(rate_hz=max(10.0, sc.camera.rate_hz), limits=limits,
                                          turn=tp)
    if smp.turn.rows != rows:
        smp = replace(smp, turn=tp)
    sm = RowStateMachine(smp, controller=ctrl, mounting=cam.mounting, camera=cam.scan_intrinsics)
    perception.reset()
    dt = 1.0 / sc.camera.rate_hz
    L = sc.field.row_length
    if t_max is None:
        t_max = rows * (L / max(rc.v, 0.05) + 40.0) + 20.0
    res = FieldTrial(start_row=start_row)
    contact = np.zeros((4, len(fld.offsets)), bool)   # wheel x row in contact
    stuck_since = math.nan
    prev_state = sm.state
    current_row = start_row
    resets = 0
    k = 0
    while k * dt <= t_max:
        t = k * dt
        pose = robot.pose
        if kind == "unet":
            t0 = time.perf_counter()
            img = ren.render(pose)
            res.render_s += time.perf_counter() - t0
            res.renders += 1
            _, det = perception.process(img)
        else:
            det = perception.process_mask(ren.label(pose))
        x, y, yaw = robot.odom
        sm.on_odom(x, y, t, yaw=yaw)
        sm.on_row(det, t)
        cmd = sm.command(t)
        robot.command(cmd.v, cmd.omega, t)
        state = sm.state
        if sm.detector_resets > resets:
            # row_state_machine calls row_detector's ~reset then: a turn started (the new row
            # is another row), its re-acquisition started (the track may hold a row the turn's
            # last arc swept across), the robot turned on the spot onto the rows
            perception.reset()
            resets = sm.detector_resets
        s, lat, _ = fld.pose_in_row(pose)
        row, lat = fld.nearest_row(lat)
        res.frames.append(FieldFrame(t, pose, state.value, (cmd.v, cmd.omega), row, lat, s))
        if state != prev_state:
            if state == RowState.EXITING and prev_state == RowState.FOLLOWING:
                # TurnParams.row_end_ahead places the row ends for the turn's footprint checks
                ahead = math.cos(pose[2] - fld.row_frame(pose[0], pose[1])[2]) >= 0
                res.exit_starts.append(L - s if ahead else s)
            if state == RowState.TURNING:
                step = sm.plan.step if sm.plan is not None else 0
                direction = 1.0 if math.cos(pose[2] - fld.row_frame(pose[0], pose[1])[2]) >= 0 \
                    else -1.0
                # + left of the travel direction; the field's row index grows to the left of +x
                target = current_row + round(step * direction)
                res.turns.append({"t": t, "from": current_row, "target": target, "step": step,
                                  "kind": sm.plan.kind if sm.plan else "", "outcome": "none"})
                res.plans.append(sm.plan)
            if state == RowState.FOLLOWING and prev_state == RowState.ACQUIRING and res.turns:
                trn = res.turns[-1]
                trn["entry_row"] = row
                tgt = trn["target"]
                s_t, lat_t, head_t = fld.pose_in_row(pose, tgt if 0 <= tgt < len(fld.offsets)
                                                     else None)
                back = math.cos(head_t) < 0
                trn["entry_lateral_cm"] = 100 * abs(lat_t)
                trn["entry_heading_deg"] = abs(math.degrees(
                    math.atan2(math.sin(head_t + (math.pi if back else 0.0)),
                               math.cos(head_t + (math.pi if back else 0.0)))))
                trn["entry_s"] = s_t
                trn["outcome"] = "ok" if row == tgt else "wrong_row"
                current_row = row
            if prev_state == RowState.EXITING and state in (RowState.TURNING, RowState.HALTED) \
                    and sm.rows_done > res.rows_completed:
                res.rows_completed = sm.rows_done
            prev_state = state
        # crop crossings: a wheel's ground rectangle touching a row centre line within the rows
        touch = wheel_row_contacts(fld, pose, smp.turn)
        res.crossings += int(np.sum(touch & ~contact))   # each new contact counts once
        contact = touch
        bs = _footprint_in_field(fld, pose, smp.turn)[1][:, 0]
        res.headland_max = max(res.headland_max, float(bs.max() - L), float(-bs.min()))
        if state in (RowState.SAFE_STOP, RowState.WAITING):
            stuck_since = t if not math.isfinite(stuck_since) else stuck_since
            if t - stuck_since > STUCK_TIMEOUT:
                break
        else:
            stuck_since = math.nan
        if state == RowState.HALTED and robot.stopped:
            break
        robot.step(dt)
        k += 1
    res.final_state = sm.state.value
    res.final_reason = sm.reason
    res.transitions = list(sm.transitions)
    if res.rows_completed < sm.rows_done:
        res.rows_completed = sm.rows_done
    return res


def field_experiment(scenario: Scenario, trials: int, seed: int, perception: str = "unet",
                     law: str = "ibvs", out: str | Path | None = None, threads: int = 1,
                     model: str | None = None, progress=None, rows: int = 6, row_step: int = 1,
                     alternate: bool = True) -> dict:
    per = make_perception(perception, threads, model)
    results = []
    t0 = time.perf_counter()
    for i in range(trials):
        tr = run_field_trial(scenario, seed + i, per, perception, law, rows, row_step, alternate)
        results.append(tr)
        if progress:
            outcomes = ",".join(x["outcome"] for x in tr.turns)
            end = tr.end
            where = (f" on row {end['row']} at s {end['s_m']:.2f} m ({end['lateral_cm']:+.1f} cm)"
                     if "row" in end else "")
            progress(f"field trial {i + 1}/{trials}: {tr.rows_completed}/{rows} rows, turns "
                     f"[{outcomes}], crossings {tr.crossings}, headland {tr.headland_max:.2f} m, "
                     f"{tr.final_state}{where}: {tr.final_reason}")
    wall = time.perf_counter() - t0
    turns = [x for tr in results for x in tr.turns]
    entered = [x for x in turns if "entry_lateral_cm" in x]
    ok = [x for x in turns if x["outcome"] == "ok"]

    def stat(vals, f):
        return float(f(vals)) if len(vals) else math.nan

    lat = [x["entry_lateral_cm"] for x in ok]
    head = [x["entry_heading_deg"] for x in ok]
    sc, _ = field_scenario(scenario, rows, row_step)
    summary = {
        "experiment": "field", "scenario": scenario.name, "perception": perception, "law": law,
        "seed": seed, "trials": trials, "rows": rows, "row_step": row_step,
        "alternate": alternate, "field_rows": sc.field.rows,
        "rows_completed_mean": float(np.mean([tr.rows_completed for tr in results])),
        "turns": len(turns),
        "switch_success_rate": len(ok) / len(turns) if turns else math.nan,
        "wrong_row_switches": int(sum(x["outcome"] == "wrong_row" for x in turns)),
        "failed_switches": int(sum(x["outcome"] == "none" for x in turns)),
        "mean_entry_lateral_cm": stat(lat, np.mean), "max_entry_lateral_cm": stat(lat, np.max),
        "mean_entry_heading_deg": stat(head, np.mean), "max_entry_heading_deg": stat(head, np.max),
        "entries": len(entered),
        "crop_crossings": int(sum(tr.crossings for tr in results)),
        "headland_depth_m": scenario.field.headland,
        "headland_max_use_m": float(max(tr.headland_max for tr in results)),
        "turn_kinds": sorted({x["kind"] for x in turns}),
        "final_states": sorted({tr.final_state for tr in results}),
        "final_reasons": sorted({tr.final_reason for tr in results}),
        "trial_ends": [tr.end for tr in results],
        # base_link's distance before the row's end when the exit started (the turn planner
        # assumes TurnParams.row_end_ahead)
        "exit_start_before_end_m": {
            k: stat([d for tr in results for d in tr.exit_starts], f)
            for k, f in (("mean", np.mean), ("min", np.min), ("max", np.max))},
        "row_end_ahead_m": TurnParams().row_end_ahead,
        "wall_s": wall,
    }
    if perception == "unet":
        summary["render_fps"] = (sum(tr.renders for tr in results)
                                 / max(1e-9, sum(tr.render_s for tr in results)))
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "summary.json").write_text(json.dumps(summary, indent=1))
        plot_field(results, sc, summary, out / "field.png")
    return summary


_STATE_COLOURS = {"FOLLOWING": "tab:blue", "EXITING": "tab:orange", "TURNING": "tab:red",
                  "ACQUIRING": "tab:purple", "SAFE_STOP": "k", "WAITING": "0.5",
                  "HALTED": "0.5"}


def plot_field(results: list[FieldTrial], scenario: Scenario, summary: dict, path: Path) -> None:
    """Top view: crop rows (green), headlands (dashed), the driven paths coloured by state
    (first trial bold, the others thin) and the first trial's wheel tracks."""
    import matplotlib  # lazy: plots only (0.8 s to import)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f = scenario.field
    fld = Field(replace(f, texture_res=0.05), seed=0)  # geometry only
    L, H = f.row_length, f.headland
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(15, 6.5),
                                 gridspec_kw={"width_ratios": [3, 1.2]})
    s = np.linspace(0, L, 100)
    for off in fld.offsets:
        xy = fld.row_point(s, off)
        ax.plot(xy[:, 0], xy[:, 1], color="green", lw=2.5, alpha=0.45, solid_capstyle="butt")
    lo, hi = fld.offsets.min() - 0.6, fld.offsets.max() + 0.6
    for s_edge in (-H, L + H):
        a, b = fld.row_point(s_edge, lo), fld.row_point(s_edge, hi)
        ax.plot([a[0], b[0]], [a[1], b[1]], "k--", lw=1)
    for s_end in (0.0, L):
        a, b = fld.row_point(s_end, lo), fld.row_point(s_end, hi)
        ax.plot([a[0], b[0]], [a[1], b[1]], color="g", lw=0.6, ls=":")
    for tr in results[::-1]:
        first = tr is results[0]
        xy = np.array([fr.pose[:2] for fr in tr.frames])
        st = [fr.state for fr in tr.frames]
        lw = 1.6 if first else 0.5
        alpha = 1.0 if first else 0.35
        j0 = 0
        for j in range(1, len(st) + 1):
            if j == len(st) or st[j] != st[j0]:
                ax.plot(xy[j0:j + 1, 0], xy[j0:j + 1, 1], color=_STATE_COLOURS.get(st[j0], "k"),
                        lw=lw, alpha=alpha)
                j0 = j
        if first:
            tp = TurnParams(body_length=scenario.robot.length, body_width=scenario.robot.width,
                            track_width=scenario.robot.track_width,
                            wheel_base=scenario.robot.wheel_base,
                            wheel_width=scenario.robot.wheel_width,
                            wheel_diameter=scenario.robot.wheel_diameter)
            for fr in tr.frames[::3]:
                w = wheel_corners(fr.pose, tp).mean(axis=1)
                ax.plot(w[:, 0], w[:, 1], ",", color="saddlebrown", alpha=0.5)
    for name, c in _STATE_COLOURS.items():
        if name in ("HALTED", "WAITING"):
            continue
        ax.plot([], [], color=c, label=name)
    ax.plot([], [], ",", color="saddlebrown", label="wheels (trial 1)")
    ax.plot([], [], "k--", label=f"headland edge ({H:g} m)")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=7, loc="upper right", ncol=2)
    ax.set_title(f"field: {summary['scenario']}, {summary['perception']} + {summary['law']}, "
                 f"{summary['trials']} trials x {summary['rows']} rows (trial 1 bold): rows "
                 f"{summary['rows_completed_mean']:.2f}, switch success "
                 f"{summary['switch_success_rate']:.2f}, wrong rows "
                 f"{summary['wrong_row_switches']}, crop crossings {summary['crop_crossings']}",
                 fontsize=9)
    ax.grid(alpha=0.2)
    # entry errors
    turns = [x for tr in results for x in tr.turns if "entry_lateral_cm" in x]
    cols = ["tab:green" if x["outcome"] == "ok" else "tab:red" for x in turns]
    bx.scatter([x["entry_lateral_cm"] for x in turns], [x["entry_heading_deg"] for x in turns],
               c=cols, s=14)
    bx.add_patch(plt.Rectangle((0, 0), 5, 3, fill=False, ls="--", color="g",
                               label="target 5 cm / 3 deg"))
    bx.set_xlabel("|lateral| at entry [cm]")
    bx.set_ylabel("|heading| at entry [deg]")
    bx.set_title(f"first FOLLOWING frame of each new row: mean {summary['mean_entry_lateral_cm']:.2f}"
                 f" cm / {summary['mean_entry_heading_deg']:.2f} deg", fontsize=8)
    bx.set_xlim(left=0)
    bx.set_ylim(bottom=0)
    bx.legend(fontsize=7)
    bx.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def summary_line(s: dict) -> str:
    return (f"field {s['perception']}+{s['law']} {s['trials']} trials x {s['rows']} rows: rows "
            f"completed {s['rows_completed_mean']:.2f}, switch success "
            f"{s['switch_success_rate']:.3f} ({s['turns']} turns, wrong row "
            f"{s['wrong_row_switches']}, failed {s['failed_switches']}), entry "
            f"{s['mean_entry_lateral_cm']:.2f} cm / {s['mean_entry_heading_deg']:.2f} deg (mean), "
            f"crop crossings {s['crop_crossings']}, headland use {s['headland_max_use_m']:.2f} of "
            f"{s['headland_depth_m']:g} m")
