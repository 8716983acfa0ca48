"""Property tests (hypothesis) of the node cores on fuzzed messages: an unusable message raises
ValueError (the node turns it into an invalid row / empty mask), never anything else; every row is
NaN-free where valid and within the scan space; every twist is finite and within the limits.

Bounded in time: ``CROPROW_FUZZ_EXAMPLES`` examples per property (default 100; the image fuzz
half of it) with a per-example deadline, so the suite stays fast; raise it for a long fuzz run.
"""

import math
import os
from datetime import timedelta

import genpy
import numpy as np
import pytest
from croprow_ros1.msg import CropRow
from geometry_msgs.msg import Twist
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from sensor_msgs.msg import Image

from croprow_ros1.nodes.controller import ControllerParams, RowController
from croprow_ros1.nodes.ros_image import SUPPORTED_ENCODINGS, msg_to_detection
from croprow_ros1.nodes.row_detector import RowDetector, RowDetectorParams
from croprow_ros1.nodes.row_state_machine import RowStateMachineDriver, RowStateMachineParams
from croprow_ros1.perception.detection import RowDetection

EXAMPLES = int(os.environ.get('CROPROW_FUZZ_EXAMPLES', '100'))
# derandomized: CI sees the same examples every run (the coverage check below must not flake);
# CROPROW_FUZZ_RANDOM=1 draws new ones for a long exploratory run
FUZZ = settings(max_examples=EXAMPLES, deadline=timedelta(seconds=2),
                derandomize=os.environ.get('CROPROW_FUZZ_RANDOM', '') != '1',
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
ENCODINGS = [*SUPPORTED_ENCODINGS, 'yuv422', '', 'bgr16', 'jpeg']
BYTES = {'u1': 1, 'u2': 2, 'f4': 4}


@st.composite
def images(draw):
    """sensor_msgs/Image with a random (often inconsistent) header and data."""
    from croprow_ros1.nodes.ros_image import _ENCODINGS

    enc = draw(st.sampled_from(ENCODINGS))
    kind, ch = _ENCODINGS.get(enc, ('u1', 3))
    h, w = draw(st.integers(0, 48)), draw(st.integers(0, 48))
    row = w * ch * BYTES[kind]
    step = max(0, row + draw(st.sampled_from([0, 0, 0, 1, 3, -1, -row])))
    size = max(0, step * h + draw(st.sampled_from([0, 0, 0, -1, 1, -step, 7])))
    if kind == 'f4' and draw(st.booleans()):  # float masks with NaN, inf and huge values
        vals = draw(st.lists(st.sampled_from([0.0, 0.5, 1.0, math.nan, math.inf, -math.inf,
                                              1e30, -3.0]), min_size=1, max_size=8))
        data = (np.resize(np.array(vals, '<f4'), max(1, size // 4)).tobytes() + bytes(4))[:size]
    else:
        data = draw(st.binary(min_size=min(size, 64), max_size=min(size, 64)))
        data = (data * (size // max(1, len(data)) + 1))[:size] if data else bytes(size)
    msg = Image(height=h, width=w, encoding=enc, is_bigendian=draw(st.booleans()), step=step)
    msg.data = data
    return msg


def _check_row(det):
    assert isinstance(det, RowDetection)
    if det.valid:
        for name in ('anchor_x', 'anchor_y', 'bottom_x', 'bottom_y', 'heading_error_rad',
                     'lateral_offset_px'):
            v = getattr(det, name)
            assert math.isfinite(v), (name, det)
        # a refitted line may cut the top edge a little outside the image, never far
        assert -512.0 <= det.anchor_x <= 1024.0 and -512.0 <= det.bottom_x <= 1024.0
        assert abs(det.heading_error_rad) <= math.pi / 2
        assert det.shifts in (0, 1, 2, 3)
    assert math.isfinite(det.confidence) and 0.0 <= det.confidence <= 1.0


@pytest.fixture(scope='module')
def detectors():
    return {mode: RowDetector(RowDetectorParams(detector=mode)) for mode in ('mask', 'exg')}


@settings(FUZZ, max_examples=max(1, EXAMPLES // 2))
@given(msg=images(), mode=st.sampled_from(['mask', 'exg']), overlay=st.booleans())
def test_row_detector_core_on_fuzzed_images(detectors, msg, mode, overlay):
    try:
        det, out = detectors[mode].process(msg, want_overlay=overlay)
    except ValueError:
        return  # the node publishes an invalid row and warns
    _check_row(det)
    if overlay:
        assert out.shape == (512, 512, 3) and out.dtype == np.uint8


floats = st.floats(allow_nan=True, allow_infinity=True)
rows = st.builds(
    RowDetection, valid=st.booleans(), anchor_x=floats, anchor_y=floats, bottom_x=floats,
    bottom_y=floats, heading_error_rad=floats, lateral_offset_px=floats, shifts=st.integers(0, 3),
    eor_detected=st.booleans(), eor_filtered=floats, confidence=floats)


def _with_eor(det, eor, filtered):
    det.eor_detected, det.eor_filtered = eor, filtered
    return det


# plausible rows (most of a sequence), some near the row's end, so the fuzz reaches FOLLOWING and
# EXITING, not only WAITING
plausible = st.builds(
    _with_eor,
    st.builds(RowDetection.from_points, st.floats(0.0, 511.0), st.just(0.0),
              st.floats(0.0, 511.0), st.just(511.0), confidence=st.floats(0.0, 1.0),
              shifts=st.sampled_from([0, 0, 0, 1, 2, 3])),
    st.booleans(), st.one_of(st.just(250.0), floats))
any_row = st.one_of(plausible, plausible, plausible, rows)


@pytest.fixture(scope='module')
def controllers():
    return {law: RowController(ControllerParams(law=law, wait_for_camera_info=False))
            for law in ('p', 'ibvs')}


@FUZZ
@given(det=st.one_of(st.none(), any_row), law=st.sampled_from(['p', 'ibvs']),
       k=st.one_of(st.none(), st.lists(floats, min_size=9, max_size=9)),
       size=st.tuples(st.integers(-2, 5000), st.integers(-2, 5000)))
def test_controller_core_on_fuzzed_rows_and_camera_infos(controllers, det, law, k, size):
    core = controllers[law]
    if k is not None:
        try:
            core.set_camera_info(k, *size)
        except ValueError:
            pass  # the node warns and keeps the old intrinsics
    twist = core.compute(det)
    if twist is not None:
        assert math.isfinite(twist.v) and math.isfinite(twist.omega)
        assert abs(twist.v) <= 1.0 and abs(twist.omega) <= 2.0


def _crop_row(det, stamp):
    from croprow_ros1.nodes.ros_image import detection_to_msg

    try:
        msg = detection_to_msg(det)
    except (ValueError, OverflowError):
        msg = CropRow()
    if stamp is not None and math.isfinite(stamp) and 0 <= stamp < 4e9:
        msg.header.stamp = genpy.Time.from_sec(stamp)
    return msg


@FUZZ
@given(steps=st.lists(st.tuples(
    st.sampled_from(['row', 'follow', 'odom', 'tick', 'junk', 'reset']),
    st.floats(0.0, 0.2), st.one_of(st.none(), any_row), st.sampled_from([0.02, 0.02, 0.1, 0.5,
                                                                         -0.5, 0.3]),
    floats, floats), max_size=80))
# one explicit path through FOLLOWING into SAFE_STOP (rows, then none for 0.6 s), so that the
# coverage check below does not hang on what the derandomized examples happen to reach
@example(steps=[('row', 0.02, RowDetection.from_points(250.0, 0.0, 260.0, 511.0, confidence=0.9),
                 0.02, 0.0, 0.0)] * 3 + [('tick', 0.2, None, 0.02, 0.0, 0.0)] * 3)
def test_state_machine_core_on_fuzzed_inputs(steps):
    d = RowStateMachineDriver(RowStateMachineParams(acquire_frames=1, stop_share=0.0,
                                                    full_share=0.0, exit_confirm_frames=1))
    t, states = 100.0, set()
    for kind, dt, det, age, a, b in steps:
        t += dt
        if kind in ('row', 'follow') and det is not None:
            kind = 'row' if kind == 'row' else 'follow'
        if kind == 'row':
            d.on_row(_crop_row(det or RowDetection.invalid(), t - age), t)
        elif kind == 'follow':
            d.on_row(_crop_row(det or RowDetection.invalid(), t - age), t)
            tw = Twist()
            tw.linear.x, tw.angular.z = a, b
            d.on_follow(tw, t)
        elif kind == 'odom':
            from nav_msgs.msg import Odometry

            o = Odometry()
            o.pose.pose.position.x, o.pose.pose.orientation.z = a, b
            o.pose.pose.orientation.w = 1.0
            d.on_odom(o, t)
        elif kind == 'junk':
            d.on_row(object(), t)
            d.on_follow(object(), t)
            d.on_odom(object(), t)
        elif kind == 'reset':
            d.reset(t)
        tick = d.tick(t)
        assert math.isfinite(tick.v) and math.isfinite(tick.omega)
        assert abs(tick.v) <= 1.0 and abs(tick.omega) <= 2.0
        assert math.isfinite(tick.time_in_state) and tick.time_in_state >= 0
        states.add(tick.state)
        if tick.state in ('WAITING', 'HALTED', 'SAFE_STOP'):
            # WAITING too: acquire_frames 1 acquires on the first good row, so the acquisition
            # turn-in (test_acquisition.py) never runs here and any motion would be a bug
            assert (tick.v, tick.omega) == (0.0, 0.0)
    _reached.update(states)


_reached: set = set()


def test_the_fuzz_reaches_every_state():
    """The state machine fuzz above is not stuck in WAITING (it runs first, in file order)."""
    assert {'WAITING', 'FOLLOWING', 'SAFE_STOP'} <= _reached, _reached


def test_msg_to_detection_roundtrip_of_fuzzed_rows():
    """The CropRow conversion the state machine decodes never yields a valid row from NaNs."""
    det = RowDetection(valid=True, anchor_x=math.nan, confidence=0.9)
    back = msg_to_detection(_crop_row(det, 1.0))
    d = RowStateMachineDriver(RowStateMachineParams(acquire_frames=1))
    assert not d.machine.is_good(back)
