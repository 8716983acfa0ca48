"""ROS-free parts of live tuning and health (croprow_ros1.nodes._live) and the cores' set_params."""

import math

import pytest

from croprow_ros1.nodes import _live
from croprow_ros1.nodes.controller import ControllerParams, RowController
from croprow_ros1.nodes.paramdoc import NODES, RECONFIGURE, tunable
from croprow_ros1.nodes.ros_image import detection_to_msg
from croprow_ros1.nodes.row_detector import RowDetector, RowDetectorParams
from croprow_ros1.nodes.row_state_machine import RowStateMachineDriver, RowStateMachineParams
from croprow_ros1.params import ParamError
from croprow_ros1.perception.detection import RowDetection

ROW_RIGHT = RowDetection.from_points(280.0, 0.0, 330.0, 511.0, confidence=0.6)


def test_input_stats_rate_latency_valid_share_and_window():
    s = _live.InputStats(window=5.0)
    assert s.summary(0.0).age_s == math.inf and math.isnan(s.summary(0.0).rate_hz)
    for k in range(11):                       # 10 Hz for 1 s, latency 10..110 ms
        s.add(k * 0.1, latency=0.01 * (k + 1), valid=k % 2 == 0)
    got = s.summary(1.25)
    assert got.count == 11 and got.rate_hz == pytest.approx(10.0)
    assert got.latency_p50_ms == pytest.approx(60.0) and got.latency_max_ms == pytest.approx(110)
    assert got.valid_share == pytest.approx(6 / 11) and got.age_s == pytest.approx(0.25)
    later = s.summary(5.45)                   # only t >= 0.45 stays in the window
    assert later.count == 6 and s.total == 11


def test_input_level_ok_stale_and_mostly_invalid():
    s = _live.InputStats()
    assert _live.input_level('image', s.summary(0.0)) == (_live.WARN, 'no image yet')
    for k in range(10):
        s.add(k * 0.1, valid=k < 3)
    level, msg = _live.input_level('crop_row', s.summary(1.0))
    assert level == _live.WARN and msg == 'only 30 % valid rows'
    assert _live.input_level('crop_row', s.summary(1.0), check_valid=False)[0] == _live.OK
    level, msg = _live.input_level('crop_row', s.summary(0.9 + _live.STALE_AFTER_S + 0.1))
    assert level == _live.WARN and msg.startswith('no crop_row for 2.1')
    s.add(3.0, valid=True)
    for k in range(10):
        s.add(3.1 + 0.1 * k, valid=True)
    assert _live.input_level('crop_row', s.summary(4.1)) == (_live.OK, 'ok')


def test_summary_values_are_formatted_and_missing_ones_marked():
    s = _live.InputStats()
    s.add(1.0, latency=0.0123, valid=True)
    values = _live.summary_values('image', s.summary(1.5))
    assert values['image latency p50 [ms]'] == '12.3' and values['image rate [Hz]'] == 'n/a'
    assert values['image age [s]'] == '0.50' and values['image valid share'] == '1.00'


def test_apply_changes_accepts_valid_and_rejects_invalid_values():
    p = ControllerParams(law='p')
    new, err = _live.apply_changes(p, {'v': 0.3, 'groups': {}, 'p_alpha': -2.0})
    assert err is None and (new.v, new.p_alpha) == (0.3, -2.0) and new.law == 'p'
    same, err = _live.apply_changes(new, {'v': 0.9, 'max_v': 0.5})
    assert same is new and isinstance(err, ParamError) and err.name == '~v'
    unchanged, err = _live.apply_changes(new, {'v': 0.3})
    assert unchanged is new and err is None


@pytest.mark.parametrize('node', sorted(RECONFIGURE))
def test_every_tunable_default_is_inside_its_reconfigure_bounds(node):
    cls, _ = NODES[node]
    names = [name for name, *_ in tunable(cls)]
    assert names, node
    for _name, _kind, default, spec in tunable(cls):
        assert spec.lo is None or default >= spec.lo
        assert spec.hi is None or default <= spec.hi


def test_controller_set_params_changes_the_law_live():
    core = RowController(ControllerParams(law='p'))
    before = core.compute(ROW_RIGHT)
    core.set_params(ControllerParams(law='p', v=0.3, p_alpha=-3.2))
    after = core.compute(ROW_RIGHT)
    assert after.v == pytest.approx(0.3) and after.omega == pytest.approx(2 * before.omega)


def test_controller_set_params_keeps_the_camera_info():
    from croprow_ros1.control.params import d435i_k

    core = RowController(ControllerParams())
    core.set_camera_info(d435i_k(), 640, 480)
    core.set_params(ControllerParams(ibvs_gain=4.0))
    assert core.camera is not None and core.compute(ROW_RIGHT) is not None
    assert core.controller.params.gain == 4.0 and core.controller.params.camera == core.camera


def test_row_detector_set_params_reaches_the_scan_and_the_eor_filter():
    core = RowDetector(RowDetectorParams(detector='mask'))
    core.set_params(RowDetectorParams(detector='mask', anchor_threshold=80.0, eor_alpha=0.5,
                                      eor_band_start=0.3))
    assert core.perception.config.scan.anchor_threshold == 80.0
    assert core.perception.eor.params.alpha == 0.5 and core.eor.band[0] == pytest.approx(153.6)


def test_state_machine_set_params_keeps_the_state():
    import genpy

    d = RowStateMachineDriver(RowStateMachineParams(acquire_frames=1))
    good = detection_to_msg(ROW_RIGHT)
    good.header.stamp = genpy.Time.from_sec(100.0)  # freshness is judged by the image stamp
    d.on_row(good, 100.0)
    assert d.tick(100.05).state == 'FOLLOWING'
    d.set_params(RowStateMachineParams(acquire_frames=1, min_confidence=0.9))
    assert d.tick(100.06).state == 'FOLLOWING'          # the state stays ...
    assert d.machine.params.min_confidence == 0.9     # ... the new threshold applies
    assert not d.machine.is_good(ROW_RIGHT)
