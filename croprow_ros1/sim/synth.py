"""`croprow synth`: a CRDLD-layout data set (image/, label/) rendered by the simulator."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np

from .. import SCAN_SIZE
from .field import Field
from .render import Camera, Renderer
from .scenario import CROPS, LIGHTS, SOILS, Scenario

#: images rendered per field before a new one is drawn
PER_FIELD = 10
#: camera variation around the scenario's: tilt +- this [deg], height times a factor in this range
TILT_VARY_DEG = 7.0
HEIGHT_VARY = (0.8, 1.2)
#: row-end frames (``row_end``): the camera from this far before the rows' end to this far past
#: it [m], turned by up to this much [deg] (a headland turn's start)
ROW_END_BEFORE = 3.0
ROW_END_PAST = 2.0
ROW_END_HEADING_DEG = 25.0


def _varied(scenario: Scenario, rng: np.random.Generator, vary: bool) -> Scenario:
    """The scenario, or (``vary``) a random variation of it: the field's crop, spacing, plants,
    curvature, gaps, weeds, soil and light are drawn at random (its row length at least 8 m);
    the camera varies around the scenario's (tilt +- 7 deg, height x 0.8-1.2), so a scenario's
    lower or steeper camera gives lower or steeper frames. The default camera (1.0 m, 35 deg)
    gives 0.8-1.2 m and 28-42 deg."""
    if not vary:
        return scenario
    f = scenario.field
    crop = str(rng.choice(CROPS))
    maize = crop == "maize"
    fld = replace(
        f, crop=crop,
        row_spacing=float(rng.uniform(0.6, 0.8) if maize else rng.uniform(0.45, 0.55)),
        plant_spacing=float(rng.uniform(0.12, 0.2) if maize else rng.uniform(0.15, 0.25)),
        plant_size=float(rng.uniform(0.06, 0.2) if maize else rng.uniform(0.04, 0.14)),
        curvature_radius=float(math.inf if rng.random() < 0.6
                               else rng.choice([-1, 1]) * rng.uniform(15, 60)),
        gap_fraction=float(rng.choice([0.0, 0.0, 0.15, 0.3])),
        weed_density=float(rng.choice([0.0, 0.0, 10.0, 40.0])),
        soil=str(rng.choice(SOILS)), light=str(rng.choice(LIGHTS)),
        shadows=bool(rng.random() < 0.4), row_length=max(f.row_length, 8.0))
    c = scenario.camera
    cam = replace(c, tilt_deg=float(np.clip(c.tilt_deg + rng.uniform(-TILT_VARY_DEG, TILT_VARY_DEG),
                                            1.0, 89.0)),
                  mount_height=float(np.clip(c.mount_height * rng.uniform(*HEIGHT_VARY), 0.1, 5.0)))
    return replace(scenario, field=fld, camera=cam)


def synthesize(n: int, out: str | Path, scenario: Scenario | None = None, seed: int = 0,
               vary: bool = True, progress=None, row_end: float = 0.0) -> int:
    """Render ``n`` frames at random poses along the rows; returns the number written.

    ``row_end``: the share of frames drawn near and past the rows' end instead (the camera from
    3 m before it to 2 m past it, heading +- 25 deg): the rows end in view, or only the bare
    headland is (an empty label, kept: "no row beyond the row's end"). Frames along the rows
    (the rest) are drawn as without it and skipped when no row is in view; at 0 the sequence is
    the same as before the option (no extra random draw)."""
    if n < 1:
        raise ValueError(f"--n must be >= 1, got {n}")
    if not 0.0 <= row_end <= 1.0:
        raise ValueError(f"--row-end must be in [0, 1], got {row_end}")
    out = Path(out)
    (out / "image").mkdir(parents=True, exist_ok=True)
    (out / "label").mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    base = scenario or Scenario()
    written = 0
    ren = fld = None
    i = 0
    while written < n and i < 3 * n:
        if i % PER_FIELD == 0:
            sc = _varied(base, rng, vary)
            fld = Field(sc.field, seed=seed * 100003 + i)
            ren = Renderer(fld, Camera(sc.camera), seed=seed + i)
        L = fld.cfg.row_length
        at_end = row_end > 0.0 and rng.random() < row_end
        if at_end:
            s = rng.uniform(L - ROW_END_BEFORE, L + ROW_END_PAST)
            turn = ROW_END_HEADING_DEG
        else:
            s = rng.uniform(0.0, L - 0.5)
            turn = 12.0
        pose = fld.start_pose(rng.uniform(-0.12, 0.12), math.radians(rng.uniform(-turn, turn)), s)
        img = ren.render(pose)
        label = ren.label(pose)
        i += 1
        if not label.any() and not at_end:
            continue
        img = cv2.resize(img, (SCAN_SIZE, SCAN_SIZE), interpolation=cv2.INTER_AREA)
        cv2.imwrite(str(out / "image" / f"{written}.jpg"), img, [cv2.IMWRITE_JPEG_QUALITY, 92])
        cv2.imwrite(str(out / "label" / f"{written}.png"), label)
        written += 1
        if progress and written % 100 == 0:
            progress(f"{written}/{n}")
    return written
