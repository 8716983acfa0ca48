"""`croprow synth`'s varied fields keep the scenario's camera pose as their centre."""

import numpy as np

from croprow_ros1.sim.scenario import CameraConfig, Scenario
from croprow_ros1.sim.synth import _varied, synthesize


def _cameras(scenario, n=200):
    rng = np.random.default_rng(3)
    return [_varied(scenario, rng, True).camera for _ in range(n)]


def test_the_camera_varies_around_the_scenario_camera():
    low = Scenario(camera=CameraConfig(mount_height=0.6, tilt_deg=45.0, forward=0.5))
    cams = _cameras(low)
    h = np.array([c.mount_height for c in cams])
    tilt = np.array([c.tilt_deg for c in cams])
    assert 0.48 <= h.min() and h.max() <= 0.72 and h.std() > 0.05
    assert 38.0 <= tilt.min() and tilt.max() <= 52.0 and tilt.std() > 2.0
    assert all(c.forward == 0.5 and c.width == 640 for c in cams)
    default = _cameras(Scenario())
    assert 0.8 <= min(c.mount_height for c in default) and max(c.mount_height for c in default) <= 1.2
    assert 28.0 <= min(c.tilt_deg for c in default) and max(c.tilt_deg for c in default) <= 42.0


def test_no_vary_keeps_the_scenario(tmp_path):
    low = Scenario(camera=CameraConfig(mount_height=0.6, tilt_deg=45.0))
    assert _varied(low, np.random.default_rng(0), False) is low
    assert synthesize(2, tmp_path, low, seed=1, vary=False) == 2
    assert len(list((tmp_path / 'label').glob('*.png'))) == 2


def _green_share(path):
    import cv2
    bgr = cv2.imread(str(path)).astype(np.int32)
    exg = 2 * bgr[:, :, 1] - bgr[:, :, 2] - bgr[:, :, 0]
    return float((exg > 40).mean())


def test_row_end_frames_keep_the_bare_headland_with_an_empty_label(tmp_path):
    """``row_end``: frames near and past the rows' end; those that see only the headland are
    written with an empty label (skipped along the rows), and hold no plant: the label ends
    where the rendered rows end."""
    import cv2
    sc = Scenario()
    assert sc.field.weed_density == 0.0
    assert synthesize(12, tmp_path / 'end', sc, seed=4, vary=False, row_end=1.0) == 12
    labels = [cv2.imread(str(tmp_path / 'end' / 'label' / f'{i}.png'), 0) for i in range(12)]
    empty = [i for i, lab in enumerate(labels) if not lab.any()]
    assert 2 <= len(empty) <= 10
    for i in empty:   # only bare soil in view
        assert _green_share(tmp_path / 'end' / 'image' / f'{i}.jpg') < 0.002
    rows = [i for i in range(12) if i not in empty]
    # rows ending in view: the label stops short of the image top on most of them
    assert sum(not labels[i][:128].any() for i in rows) >= len(rows) // 2
    assert max(_green_share(tmp_path / 'end' / 'image' / f'{i}.jpg') for i in rows) > 0.01
    synthesize(6, tmp_path / 'along', sc, seed=4, vary=False)   # along the rows: never empty
    for i in range(6):
        assert cv2.imread(str(tmp_path / 'along' / 'label' / f'{i}.png'), 0).any()


def test_row_end_off_draws_no_extra_random_number_and_bad_shares_are_refused(tmp_path, monkeypatch):
    """At ``row_end`` 0 the poses are those drawn without the option (older data sets can be
    rendered again); any positive share draws one more number per frame, so the poses move."""
    import pytest

    from croprow_ros1.sim import synth as synth_mod

    def poses(row_end):
        seen = []

        def render(self, pose):
            seen.append(tuple(pose))
            return np.zeros((480, 640, 3), np.uint8)

        monkeypatch.setattr(synth_mod.Renderer, 'render', render)
        monkeypatch.setattr(synth_mod.Renderer, 'label',
                            lambda self, pose: np.full((512, 512), 255, np.uint8))
        kw = {} if row_end is None else {'row_end': row_end}
        synthesize(5, tmp_path / str(row_end), Scenario(), seed=9, vary=True, **kw)
        return seen

    assert poses(0.0) == poses(None)
    assert poses(1e-9) != poses(0.0)
    for bad in (-0.1, 1.5, float('nan')):
        with pytest.raises(ValueError, match='row-end'):
            synthesize(1, tmp_path / 'c', Scenario(), row_end=bad)
