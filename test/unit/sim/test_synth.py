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
