"""Pinhole camera on the robot, the frame renderer and the per-frame ground truth.

The ground (soil, weeds, shadows) is the field's texture warped through the ground-plane
homography of the camera pose (one ``cv2.warpPerspective``); the plants are projected 3D leaf
polygons filled far to near. Ground truth per frame: a CRDLD-style label (one 6 px line per row
in the 512x512 scan space, ending at the row's end) and the true central row, chosen as
``evaluation.ground_truth`` does from a label (the row line whose bottom intersection lies
nearest W/2 among the lines reaching the lower half), fitted to the projected row centre line.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from .. import SCAN_SIZE
from ..control.geometry import c_M_e
from ..control.params import CameraIntrinsics, CameraMounting
from ..evaluation.ground_truth import GroundTruthLine, GroundTruthRow
from .field import Field
from .scenario import CameraConfig

LABEL_WIDTH_PX = 6  # CRDLD v2.1 test labels: 6 px at 512x512


class Camera:
    """Intrinsics (full image) and mounting of the scenario's camera."""

    def __init__(self, cfg: CameraConfig | None = None):
        self.cfg = cfg = cfg or CameraConfig()
        self.K = np.array(cfg.k_matrix(), float).reshape(3, 3)
        self.mounting = CameraMounting(height=cfg.mount_height, tilt=math.radians(cfg.tilt_deg),
                                       forward=cfg.forward)
        self._M = c_M_e(self.mounting)
        self.width, self.height = int(cfg.width), int(cfg.height)

    @property
    def scan_intrinsics(self) -> CameraIntrinsics:
        """The intrinsics as the nodes get them from camera_info, scaled to the scan space."""
        return CameraIntrinsics.from_camera_info(self.cfg.k_matrix(), self.width, self.height)

    def world_to_camera(self, pose) -> tuple[np.ndarray, np.ndarray]:
        """(A, b): camera coordinates of a world point P are A @ P + b at robot ``pose``."""
        x, y, yaw = pose
        c, s = math.cos(yaw), math.sin(yaw)
        Rz_T = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        A = self._M[:3, :3] @ Rz_T
        b = self._M[:3, 3] - A @ np.array([x, y, 0.0])
        return A, b

    def ground_homography(self, pose) -> np.ndarray:
        """Pixel homography of the ground plane z = 0 (world x, y, 1 -> image u, v, w)."""
        A, b = self.world_to_camera(pose)
        return self.K @ np.column_stack([A[:, 0], A[:, 1], b])

    def horizon_v(self) -> float:
        """Image row of the horizon (above it: sky)."""
        return self.cfg.cy - self.cfg.fy * math.tan(self.mounting.tilt)

    def project(self, pose, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(uv (..., 2), depth (...)) of world points (..., 3)."""
        A, b = self.world_to_camera(pose)
        pc = pts @ A.T + b
        z = pc[..., 2]
        zs = np.where(z > 1e-6, z, 1e-6)
        u = self.K[0, 0] * pc[..., 0] / zs + self.K[0, 2]
        v = self.K[1, 1] * pc[..., 1] / zs + self.K[1, 2]
        return np.stack([u, v], axis=-1), z

    def to_scan(self, uv: np.ndarray) -> np.ndarray:
        """Image pixels (..., 2) in the 512x512 scan space (the full image resized, as cv2.resize
        maps pixel centres: u' = (u + 0.5) * s - 0.5)."""
        s = np.array([SCAN_SIZE / self.width, SCAN_SIZE / self.height])
        return (np.asarray(uv, float) + 0.5) * s - 0.5


class Renderer:
    """Renders camera frames, labels and the true central row of a field."""

    def __init__(self, field: Field, camera: Camera, seed: int = 0):
        self.field, self.camera = field, camera
        rng = np.random.default_rng(seed + 7919)
        w, h = camera.width, camera.height
        T = np.array([[field.tex_res, 0.0, field.tex_origin[0]],
                      [0.0, field.tex_res, field.tex_origin[1]], [0.0, 0.0, 1.0]])
        self._tex_to_world = T
        sigma = camera.cfg.noise * (1.6 if field.cfg.light == "dusk" else 1.0)
        self._noise = []
        for _ in range(6 if sigma > 0 else 0):
            n = rng.normal(0, sigma, (h, w, 3))
            self._noise.append((np.clip(n, 0, 255).astype(np.uint8),
                                np.clip(-n, 0, 255).astype(np.uint8)))
        self._frame = 0
        self._sky = np.array([225, 205, 185], float) * field.light_gain
        self._ground_mean = field.texture.reshape(-1, 3).mean(axis=0)

    # -- images ------------------------------------------------------------------------------

    def render(self, pose) -> np.ndarray:
        """BGR uint8 camera frame (height x width) at robot ``pose`` (x, y, yaw)."""
        cam, fld = self.camera, self.field
        w, h = cam.width, cam.height
        H = cam.ground_homography(pose) @ self._tex_to_world
        img = cv2.warpPerspective(fld.texture, H, (w, h), flags=cv2.INTER_LINEAR,
                                  borderMode=cv2.BORDER_CONSTANT,
                                  borderValue=tuple(float(v) for v in self._ground_mean))
        hv = cam.horizon_v()
        if hv > -1:  # sky above the horizon (with a hazy band under it)
            top = min(h, math.ceil(hv + 2))
            img[:top] = np.clip(self._sky, 0, 255).astype(np.uint8)
        self._draw_robot_shadow(img, pose)
        self._draw_plants(img, pose)
        if self._noise:
            pos, neg = self._noise[self._frame % len(self._noise)]
            cv2.add(img, pos, dst=img)
            cv2.subtract(img, neg, dst=img)
        self._frame += 1
        return img

    def _draw_plants(self, img: np.ndarray, pose) -> None:
        cam, p = self.camera, self.field.plants
        if len(p.verts) == 0:
            return
        w, h = cam.width, cam.height
        base = np.column_stack([p.base, np.zeros(len(p.base))])
        uv, z = cam.project(pose, base)
        m = 0.6 * max(w, h)
        vis = (z > 0.15) & (uv[:, 0] > -m) & (uv[:, 0] < w + m) & (uv[:, 1] > -m) & (uv[:, 1] < h + m)
        leaves = np.flatnonzero(vis[p.plant])
        if leaves.size == 0:
            return
        luv, lz = cam.project(pose, p.verts[leaves])
        ok = lz.min(axis=1) > 0.05
        leaves, luv, lz = leaves[ok], luv[ok], lz[ok]
        order = np.argsort(-lz.mean(axis=1), kind="stable")
        pts = np.round(np.clip(luv, -4 * w, 5 * w) * 16).astype(np.int32)
        colours = p.colour[leaves]
        for i in order:
            c = colours[i]
            cv2.fillPoly(img, [pts[i]], (float(c[0]), float(c[1]), float(c[2])), cv2.LINE_AA, 4)

    def _draw_robot_shadow(self, img: np.ndarray, pose) -> None:
        fld = self.field
        if fld.shadow_strength <= 0:
            return
        # the robot body (Husky ~1 m x 0.67 m, 0.4 m high) and the camera mast, on the ground
        # along the sun ray
        x, y, yaw = pose
        c, s = math.cos(yaw), math.sin(yaw)
        body = np.array([[-0.5, -0.34, 0.4], [0.5, -0.34, 0.4], [0.5, 0.34, 0.4],
                         [-0.5, 0.34, 0.4], [0.38, -0.04, 1.05], [0.42, 0.04, 1.05]])
        wx = x + c * body[:, 0] - s * body[:, 1]
        wy = y + s * body[:, 0] + c * body[:, 1]
        g = np.column_stack([wx, wy]) - body[:, 2:3] * fld.sun
        hull = cv2.convexHull(g.astype(np.float32)).reshape(-1, 2)
        uv, z = self.camera.project(pose, np.column_stack([hull, np.zeros(len(hull))]))
        if np.any(z <= 0.05):
            return
        mask = np.zeros(img.shape[:2], np.uint8)
        cv2.fillPoly(mask, [np.round(uv * 16).astype(np.int32)], 255, cv2.LINE_AA, 4)
        if mask.any():
            k = 1.0 - fld.shadow_strength * cv2.GaussianBlur(mask, (0, 0), 4).astype(np.float32) / 255.0
            img[:] = (img * k[:, :, None]).astype(np.uint8)

    # -- ground truth ------------------------------------------------------------------------

    def _row_polylines(self, pose) -> list[np.ndarray]:
        """Each row's visible centre line in scan-space pixels (N x 2, N may be 0)."""
        fld, cam = self.field, self.camera
        s_robot, _, tang = fld.row_frame(pose[0], pose[1])
        L = fld.cfg.row_length
        if math.cos(pose[2] - tang) >= 0.0:  # facing along the rows: they lie ahead
            s = np.arange(max(0.0, s_robot - 1.0), L + 1e-9, 0.02)
            if s.size == 0 or L < s_robot - 1.0:
                return [np.zeros((0, 2)) for _ in fld.offsets]
            s = np.append(s, L)
        else:  # facing back along the rows (the next row of a field, a headland turn)
            hi = min(L, s_robot + 1.0)
            s = np.arange(max(0.0, s_robot - 20.0), hi + 1e-9, 0.02)
            if s.size == 0 or hi < 0.0:
                return [np.zeros((0, 2)) for _ in fld.offsets]
            s = np.append(s, hi)
        out = []
        for off in fld.offsets:
            xy = fld.row_point(s, off)
            uv, z = cam.project(pose, np.column_stack([xy, np.zeros(len(xy))]))
            out.append(cam.to_scan(uv[z > 0.05]))
        return out

    def label(self, pose) -> np.ndarray:
        """CRDLD-style label: 512x512 uint8, one 6 px white line per visible row."""
        mask = np.zeros((SCAN_SIZE, SCAN_SIZE), np.uint8)
        for q in self._row_polylines(pose):
            if len(q) >= 2:
                pts = np.round(np.clip(q, -1e4, 1e4) * 16).astype(np.int32)
                cv2.polylines(mask, [pts], False, 255, LABEL_WIDTH_PX, cv2.LINE_8, 4)
        return mask

    def true_row(self, pose) -> GroundTruthRow | None:
        """The true central row in scan space (None when no row is in view)."""
        lines = []
        for q in self._row_polylines(pose):
            inside = (q[:, 0] >= 0) & (q[:, 0] <= SCAN_SIZE - 1) & (q[:, 1] >= 0) & \
                (q[:, 1] <= SCAN_SIZE - 1) if len(q) else np.zeros(0, bool)
            q = q[inside]
            if len(q) < 2:
                continue
            seg = np.linalg.norm(np.diff(q, axis=0), axis=1)
            length = float(seg.sum())
            if length < 30.0:
                continue
            # uniform along the image polyline, as a drawn label's pixels are
            cum = np.concatenate([[0.0], np.cumsum(seg)])
            t = np.linspace(0.0, length, max(2, int(length)))
            pts = np.column_stack([np.interp(t, cum, q[:, 0]), np.interp(t, cum, q[:, 1])])
            c = pts.mean(axis=0)
            _, _, vt = np.linalg.svd(pts - c, full_matrices=False)
            d = vt[0] if vt[0][1] >= 0 else -vt[0]
            if d[1] < 1e-6:
                continue
            proj = (pts - c) @ d
            p0, p1 = c + proj.min() * d, c + proj.max() * d
            lines.append(GroundTruthLine(float(c[0]), float(c[1]), float(d[0]), float(d[1]), len(pts),
                                         float(p0[0]), float(p0[1]), float(p1[0]), float(p1[1])))
        if not lines:
            return None
        reach = [i for i, ln in enumerate(lines) if max(ln.y0, ln.y1) >= 0.5 * SCAN_SIZE]
        cand = reach or list(range(len(lines)))
        k = min(cand, key=lambda i: abs(lines[i].bottom_x - SCAN_SIZE / 2.0))
        ln = lines[k]
        return GroundTruthRow(heading_error_deg=ln.heading_error_deg, bottom_x=ln.bottom_x, top_x=ln.top_x,
                              a=ln.a, b=ln.b, central_index=k, lines=lines)
