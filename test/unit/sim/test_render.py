"""Renderer: images, labels and the true central row agree with the geometry and the CRDLD
ground-truth code; rendering is deterministic per seed."""

import math

import numpy as np
import pytest

from croprow_ros1.evaluation.ground_truth import central_row_from_label
from croprow_ros1.sim.field import Field
from croprow_ros1.sim.render import Camera, Renderer
from croprow_ros1.sim.scenario import Scenario


def _renderer(seed=0, **field):
    sc = Scenario().with_field(**field)
    return Renderer(Field(sc.field, seed=seed), Camera(sc.camera), seed=seed)


@pytest.fixture(scope="module")
def default():
    return _renderer(0, rows=5, row_length=4.0, headland=2.0)


def test_image_shape_and_plants_visible(default):
    img = default.render((0.5, 0.0, 0.0))
    assert img.shape == (480, 640, 3) and img.dtype == np.uint8
    b, g, r = (img[..., i].astype(int) for i in range(3))
    green = (g > r + 10) & (g > b + 10)
    assert 0.005 < green.mean() < 0.5  # some plants, mostly soil
    # the plants of the central row are under the image's centre column
    cols = green.mean(axis=0)
    assert cols[300:340].mean() > cols[:100].mean() * 0.8


def test_truth_on_the_row_is_the_image_centre_line(default):
    gt = default.true_row((0.5, 0.0, 0.0))
    assert gt is not None
    assert abs(gt.heading_error_deg) < 0.2
    assert abs(gt.bottom_x - 255.5) < 1.0


def test_truth_follows_offset_and_heading(default):
    # robot 10 cm right of the row: the row appears on the left, converging to the centre;
    # robot turned left: the row appears on the right, its far end further right
    right = default.true_row((0.5, -0.1, 0.0))
    turned = default.true_row((0.5, 0.0, math.radians(5)))
    assert right.bottom_x < 255.5 - 20 and right.heading_error_deg < -1.0
    assert turned.bottom_x > 255.5 + 20 and turned.top_x > turned.bottom_x


def test_truth_matches_the_label_through_the_crdld_code(default):
    for pose in [(0.5, 0.0, 0.0), (1.0, 0.06, math.radians(6)), (0.2, -0.1, math.radians(-9))]:
        mine = default.true_row(pose)
        lab = central_row_from_label(default.label(pose))
        assert abs(mine.heading_error_deg - lab.heading_error_deg) < 1.0
        assert abs(mine.bottom_x - lab.bottom_x) < 3.0


def test_label_ends_at_the_row_end(default):
    near_end = default.label((2.5, 0.0, 0.0))
    far = default.label((-0.5, 0.0, 0.0))
    rows_with_label = lambda m: np.flatnonzero(m.any(axis=1))  # noqa: E731
    assert rows_with_label(far)[0] == 0
    assert rows_with_label(near_end)[0] > 100  # the headland is bare in the upper image
    assert default.label((8.0, 0.0, 0.0)).sum() == 0
    assert default.true_row((8.0, 0.0, 0.0)) is None


def test_deterministic_per_seed():
    a = _renderer(3, rows=3, row_length=3.0, headland=1.0).render((0.3, 0.0, 0.1))
    b = _renderer(3, rows=3, row_length=3.0, headland=1.0).render((0.3, 0.0, 0.1))
    c = _renderer(4, rows=3, row_length=3.0, headland=1.0).render((0.3, 0.0, 0.1))
    assert np.array_equal(a, b) and not np.array_equal(a, c)


@pytest.mark.parametrize("field", [
    dict(crop="maize", row_spacing=0.75, plant_size=0.12, soil="dark", light="cloudy"),
    dict(curvature_radius=-20.0, soil="residue", light="dusk", shadows=True, weed_density=15.0,
         gap_fraction=0.3),
    dict(soil="wet", shadows=True),
])
def test_variations_render(field):
    r = _renderer(1, rows=3, row_length=3.0, headland=1.0, **field)
    img = r.render((0.3, 0.0, 0.0))
    assert img.shape == (480, 640, 3) and np.isfinite(img).all()
    assert r.true_row((0.3, 0.0, 0.0)) is not None


def test_curved_row_frame_round_trip():
    f = Field(Scenario().with_field(curvature_radius=15.0, rows=3, row_length=3.0,
                                    headland=1.0).field, seed=0)
    x, y = f.row_point(2.0, 0.1)
    s, lat, tang = f.row_frame(float(x), float(y))
    assert abs(s - 2.0) < 1e-9 and abs(lat - 0.1) < 1e-9 and abs(tang - 2.0 / 15.0) < 1e-9
    # a curved row seen from a straight-heading robot: the truth turns with the row
    r = Renderer(f, Camera(Scenario().camera))
    gt = r.true_row(f.start_pose(0.0, 0.0, 1.0))
    assert gt.heading_error_deg > 1.0 and gt.top_x < gt.bottom_x  # bends left: the far end lies left
