"""Procedural crop field on the ground plane: row geometry, plants with leaves, weeds, soil.

World frame: x along the central row at its start, y to the left, z up (metres). The central row
(index ``rows // 2``) starts at the origin heading +x and has arc length ``row_length``; it is
straight or an arc of signed radius R (R > 0 bends left). The other rows are concentric, spaced
``row_spacing`` apart, and end on the same radial line; beyond it lies the headland (bare soil).

Plants are 3D leaf polygons (sugar beet: a rosette of broad rising leaves; maize: long narrow
arching leaves in one plane on a short stem), drawn per frame by the renderer. The soil, weeds,
crop residue and the plants' cast shadows are baked into a top-down ground texture that the
renderer warps through the camera's ground homography.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from .scenario import FieldConfig

#: soil base colours (BGR) and texture contrast
_SOIL = {
    "bright": ((122, 134, 146), 16.0),
    "dark": ((50, 62, 82), 14.0),
    "wet": ((40, 50, 66), 12.0),
    "residue": ((92, 112, 132), 20.0),
}
#: light: (gain, BGR tint, contrast, sun elevation [deg], shadow strength)
_LIGHT = {
    "sunny": (1.05, (0.95, 1.0, 1.06), 1.1, 40.0, 0.45),
    "cloudy": (0.85, (1.06, 1.0, 0.94), 0.8, 65.0, 0.15),
    "dusk": (0.55, (0.78, 0.95, 1.18), 0.9, 12.0, 0.35),
}


@dataclass
class Plants:
    """Leaf polygons of every plant: ``verts`` (n_leaves, K, 3) world points, ``colour``
    (n_leaves, 3) BGR, ``plant`` (n_leaves,) index into ``base`` (n_plants, 2)."""

    base: np.ndarray
    row: np.ndarray
    verts: np.ndarray
    colour: np.ndarray
    plant: np.ndarray


class Field:
    """Geometry, plants and ground texture of one procedural field."""

    def __init__(self, cfg: FieldConfig | None = None, seed: int = 0):
        self.cfg = cfg = cfg or FieldConfig()
        self.rng = np.random.default_rng(seed)
        self.R = float(cfg.curvature_radius)
        self.central = cfg.rows // 2
        self.offsets = (np.arange(cfg.rows) - self.central) * cfg.row_spacing
        gain, tint, contrast, elev, strength = _LIGHT[cfg.light]
        self.light_gain = np.array(tint) * gain
        self.contrast = contrast
        az = self.rng.uniform(0, 2 * math.pi)
        self.sun = np.array([math.cos(az), math.sin(az)]) / math.tan(math.radians(elev))
        self.shadow_strength = strength if cfg.shadows else 0.0
        self.plants = self._make_plants()
        self._make_texture()

    # -- row geometry ------------------------------------------------------------------------

    @property
    def straight(self) -> bool:
        return not math.isfinite(self.R)

    def row_point(self, s, lat) -> np.ndarray:
        """World (x, y) of arc length ``s`` along the central row, ``lat`` to its left."""
        s, lat = np.broadcast_arrays(np.asarray(s, float), np.asarray(lat, float))
        if self.straight:
            return np.stack([s, lat], axis=-1)
        phi = s / self.R
        r = self.R - lat
        return np.stack([r * np.sin(phi), self.R - r * np.cos(phi)], axis=-1)

    def row_frame(self, x: float, y: float) -> tuple[float, float, float]:
        """(s, lateral, tangent angle) of a world point relative to the central row."""
        if self.straight:
            return float(x), float(y), 0.0
        R = self.R
        dx, dy = x, y - R
        phi = math.atan2(dx / R, -dy / R)
        lat = R - (dx * math.sin(phi) - dy * math.cos(phi))
        return R * phi, lat, phi

    def nearest_row(self, lateral: float) -> tuple[int, float]:
        """(index of the row nearest to ``lateral`` [m] from the central row, the offset from it)."""
        row = int(np.argmin(np.abs(self.offsets - lateral)))
        return row, lateral - float(self.offsets[row])

    def pose_in_row(self, pose, row: int | None = None) -> tuple[float, float, float]:
        """(s along the row, lateral offset [m, left +], heading [rad]) of a robot pose
        relative to row ``row`` (default: the central row)."""
        s, lat, tang = self.row_frame(pose[0], pose[1])
        off = 0.0 if row is None else float(self.offsets[row])
        head = math.atan2(math.sin(pose[2] - tang), math.cos(pose[2] - tang))
        return s, lat - off, head

    def start_pose(self, lateral: float, heading: float, along: float = 0.0):
        """World pose at arc length ``along`` on the central row, offset and turned."""
        x, y = self.row_point(along, lateral)
        tang = 0.0 if self.straight else along / self.R
        return float(x), float(y), tang + heading

    # -- plants ------------------------------------------------------------------------------

    def _positions(self) -> tuple[np.ndarray, np.ndarray]:
        cfg, rng = self.cfg, self.rng
        ss, rows = [], []
        for i, off in enumerate(self.offsets):
            scale = 1.0 if self.straight else self.R / (self.R - off)
            n = int(cfg.row_length / (cfg.plant_spacing * scale)) + 1
            s = np.arange(n) * cfg.plant_spacing * scale + rng.uniform(0, 0.5) * cfg.plant_spacing
            s = s + rng.normal(0, 0.15 * cfg.plant_spacing, n)
            keep = np.ones(n, bool)
            if cfg.gap_fraction > 0:  # two-state chain: gaps of about 3 plants on average
                p_end = 1.0 / 3.0
                p_start = p_end * cfg.gap_fraction / max(1e-6, 1.0 - cfg.gap_fraction)
                gap = rng.random() < cfg.gap_fraction
                for k in range(n):
                    gap = (rng.random() >= p_end) if gap else (rng.random() < p_start)
                    keep[k] = not gap
            s = s[keep & (s >= 0) & (s <= cfg.row_length)]
            ss.append(s)
            rows.append(np.full(len(s), i))
        return np.concatenate(ss), np.concatenate(rows)

    def _make_plants(self) -> Plants:
        cfg, rng = self.cfg, self.rng
        s, rows = self._positions()
        lat = self.offsets[rows] + rng.normal(0, 0.012 + 0.1 * cfg.plant_size, len(s))
        base = self.row_point(s, lat).reshape(-1, 2)
        size = cfg.plant_size * rng.lognormal(0.0, 0.18, len(s))
        verts, colours, owner = [], [], []
        leaf = _beet_leaf if cfg.crop == "sugar_beet" else _maize_leaf
        base_bgr = np.array((45, 128, 72) if cfg.crop == "sugar_beet" else (52, 140, 98), float)
        for k in range(len(s)):
            n_leaves = int(rng.integers(5, 9)) if cfg.crop == "sugar_beet" else int(rng.integers(4, 7))
            yaw0 = rng.uniform(0, 2 * math.pi)
            for j in range(n_leaves):
                if cfg.crop == "sugar_beet":
                    yaw = yaw0 + 2 * math.pi * j / n_leaves + rng.normal(0, 0.25)
                    inner = j >= n_leaves - 2  # young inner leaves: small and upright
                    length = size[k] * (0.55 if inner else rng.uniform(0.8, 1.1))
                    elev = math.radians(rng.uniform(55, 70) if inner else rng.uniform(25, 45))
                    poly = leaf(length, elev)
                else:
                    yaw = yaw0 + math.pi * j + rng.normal(0, 0.3)
                    length = size[k] * rng.uniform(1.2, 2.0) * (0.6 + 0.4 * j / n_leaves)
                    stem = size[k] * (0.15 + 0.5 * j / n_leaves)
                    elev = math.radians(rng.uniform(35, 60))
                    poly = leaf(length, elev, stem)
                c, sn = math.cos(yaw), math.sin(yaw)
                w = np.empty_like(poly)
                w[:, 0] = base[k, 0] + c * poly[:, 0] - sn * poly[:, 1]
                w[:, 1] = base[k, 1] + sn * poly[:, 0] + c * poly[:, 1]
                w[:, 2] = poly[:, 2]
                verts.append(w)
                # brighter towards the sun-facing, flatter leaves; random variation per leaf
                shade = rng.uniform(0.8, 1.2) * (0.85 + 0.3 * math.cos(elev))
                colours.append(base_bgr * shade * rng.uniform(0.92, 1.08, 3))
                owner.append(k)
        if not verts:
            empty = np.zeros((0, 10, 3))
            return Plants(base, rows, empty, np.zeros((0, 3)), np.zeros(0, int))
        col = np.clip(self._light(np.asarray(colours)), 0, 255)
        return Plants(base, rows, np.asarray(verts), col, np.asarray(owner))

    def _light(self, bgr: np.ndarray) -> np.ndarray:
        return bgr * self.light_gain

    # -- ground texture ----------------------------------------------------------------------

    def _make_texture(self) -> None:
        cfg, rng = self.cfg, self.rng
        s = np.linspace(-4.0, cfg.row_length + cfg.headland, 200)
        half = self.offsets.max() + 4.0
        pts = np.concatenate([self.row_point(s, -half), self.row_point(s, half)])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        res = cfg.texture_res
        span = hi - lo
        res = max(res, float(span.max()) / 6000.0)  # keep the texture within 6000 px a side
        w, h = (np.ceil(span / res).astype(int) + 1).tolist()
        self.tex_origin, self.tex_res = lo, res
        base, amp = _SOIL[cfg.soil]
        tex = np.empty((h, w, 3), np.float32)
        tex[:] = base
        noise = np.zeros((h, w), np.float32)
        for cell, a in ((0.6, 0.5), (0.12, 0.5), (0.03, 0.6), (0.008, 0.7)):
            gw, gh = max(2, int(w * res / cell)), max(2, int(h * res / cell))
            g = rng.normal(0, 1, (gh, gw)).astype(np.float32)
            noise += a * cv2.resize(g, (w, h), interpolation=cv2.INTER_CUBIC)
        tex += (amp * noise)[:, :, None] * np.array([0.9, 1.0, 1.05], np.float32)
        area = w * h * res * res
        px = 1.0 / res

        def ellipses(n, rmin, rmax, colour_fn):
            cx = rng.uniform(0, w, n)
            cy = rng.uniform(0, h, n)
            ax = rng.uniform(rmin, rmax, n) * px
            ay = ax * rng.uniform(0.5, 1.0, n)
            ang = rng.uniform(0, 180, n)
            for i in range(n):
                cv2.ellipse(tex, ((float(cx[i]), float(cy[i])), (float(2 * ax[i]) + 1, float(2 * ay[i]) + 1),
                                  float(ang[i])), colour_fn(), -1, cv2.LINE_AA)

        if cfg.soil == "bright":  # chalk stones
            ellipses(int(120 * area), 0.003, 0.018,
                     lambda: tuple(float(v) for v in rng.uniform(175, 225) * np.array([0.97, 1.0, 1.02])))
        else:  # clods
            ellipses(int(25 * area), 0.005, 0.02,
                     lambda: tuple(float(v) for v in np.array(base) * rng.uniform(0.6, 1.4)))
        if cfg.soil == "wet":  # glossy puddle patches
            for _ in range(int(0.3 * area)):
                c = (float(rng.uniform(0, w)), float(rng.uniform(0, h)))
                ax = float(rng.uniform(0.1, 0.5) * px)
                cv2.ellipse(tex, (c, (2 * ax, ax * rng.uniform(0.5, 1.5)), float(rng.uniform(0, 180))),
                            (95.0, 100.0, 105.0), -1, cv2.LINE_AA)
            tex = cv2.GaussianBlur(tex, (0, 0), 1.0)
        if cfg.soil == "residue":  # straw
            n = int(180 * area)
            x0, y0 = rng.uniform(0, w, n), rng.uniform(0, h, n)
            ln, ang = rng.uniform(0.02, 0.09, n) * px, rng.uniform(0, math.pi, n)
            for i in range(n):
                col = tuple(float(v) for v in np.array((120, 170, 195)) * rng.uniform(0.75, 1.1))
                cv2.line(tex, (int(x0[i]), int(y0[i])),
                         (int(x0[i] + ln[i] * math.cos(ang[i])), int(y0[i] + ln[i] * math.sin(ang[i]))),
                         col, max(1, int(0.003 * px)), cv2.LINE_AA)
        if cfg.weed_density > 0:
            self._draw_weeds(tex, int(cfg.weed_density * area))
        if self.shadow_strength > 0:
            shadow = np.zeros((h, w), np.float32)
            self._draw_plant_shadows(shadow)
            shadow = cv2.GaussianBlur(shadow, (0, 0), 0.01 * px)
            tex *= (1.0 - self.shadow_strength * shadow)[:, :, None]
        mean = tex.mean(axis=(0, 1), keepdims=True)
        tex = (tex - mean) * self.contrast + mean
        self.texture = np.clip(self._light(tex), 0, 255).astype(np.uint8)

    def world_to_tex(self, xy: np.ndarray) -> np.ndarray:
        return (np.asarray(xy) - self.tex_origin) / self.tex_res

    def _draw_weeds(self, tex: np.ndarray, n: int) -> None:
        rng, px = self.rng, 1.0 / self.tex_res
        pos = rng.uniform(0, 1, (n, 2)) * np.array(tex.shape[1::-1])
        for i in range(n):
            c = pos[i]
            size = rng.uniform(0.01, 0.05) * px
            col = tuple(float(v) for v in np.array((40, 120, 85)) * rng.uniform(0.7, 1.25, 3))
            if rng.random() < 0.5:  # broadleaf: small rosette
                for _j in range(int(rng.integers(3, 6))):
                    a = rng.uniform(0, 360)
                    off = 0.5 * size * np.array([math.cos(math.radians(a)), math.sin(math.radians(a))])
                    cv2.ellipse(tex, ((float(c[0] + off[0]), float(c[1] + off[1])),
                                      (float(size) + 1, float(0.45 * size) + 1), a), col, -1, cv2.LINE_AA)
            else:  # grass: thin blades
                for _j in range(int(rng.integers(3, 7))):
                    a = rng.uniform(0, 2 * math.pi)
                    ln = size * rng.uniform(1.0, 2.0)
                    cv2.line(tex, (int(c[0]), int(c[1])),
                             (int(c[0] + ln * math.cos(a)), int(c[1] + ln * math.sin(a))), col,
                             max(1, int(0.004 * px)), cv2.LINE_AA)

    def _draw_plant_shadows(self, shadow: np.ndarray) -> None:
        p = self.plants
        if len(p.verts) == 0:
            return
        g = p.verts[:, :, :2] - p.verts[:, :, 2:3] * self.sun  # along the sun ray to z = 0
        t = np.round(self.world_to_tex(g) * 16).astype(np.int32)
        cv2.fillPoly(shadow, list(t), 1.0, cv2.LINE_8, 4)


def _outline(ts: np.ndarray, hw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closed outline (index into ts, side) of a leaf: base, left edge, tip, right edge."""
    left = list(range(len(ts)))
    right = list(range(len(ts) - 2, 0, -1))
    idx = np.array(left + right)
    side = np.array([1.0] * len(left) + [-1.0] * len(right))
    return idx, side


_T = np.array([0.0, 0.15, 0.35, 0.6, 0.82, 1.0])
_IDX, _SIDE = _outline(_T, _T)


def _beet_leaf(length: float, elev: float) -> np.ndarray:
    """Sugar-beet leaf (petiole + broad blade) rising at ``elev``: (10, 3) local points, x along
    the leaf, z up."""
    t = _T
    r = 0.08 * length + t * length * math.cos(elev) * 0.95
    z = np.maximum(0.004, length * (math.sin(elev) * t - 0.35 * t * t) + 0.01)
    hw = 0.27 * length * np.sin(math.pi * np.clip(t * 0.95 + 0.03, 0, 1)) ** 0.8
    hw[0] = 0.02 * length
    return np.column_stack([r[_IDX], _SIDE * hw[_IDX], z[_IDX]])


def _maize_leaf(length: float, elev: float, stem: float) -> np.ndarray:
    """Maize leaf: long, narrow, rising from the stem at ``stem`` height and arching down."""
    t = _T
    r = 0.01 + t * length * 0.9
    z = np.maximum(0.004, stem + length * (math.sin(elev) * t - 0.75 * t * t))
    hw = 0.055 * length * (1.0 - t ** 2) * np.clip(t * 4, 0.35, 1.0)
    hw[-1] = 0.0
    return np.column_stack([r[_IDX], _SIDE * hw[_IDX], z[_IDX]])
