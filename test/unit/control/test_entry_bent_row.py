"""Row switching in a bent field: the scan's straight line of a bent row is a chord that reads
beside base_link and turned towards the bend although the robot is on the row; after a bent
row's exit the target row is read as bent as that one (docs/sim.md "Row switching in bent
fields"). The bent rows here are the simulator's true label, scanned by the nodes' scan."""

from __future__ import annotations

import math

import pytest
from test_state_machine_field import World, headland

from croprow_ros1.control.exit import RowLine
from croprow_ros1.control.headland_turn import bent_row_reading, row_in_base_link
from croprow_ros1.control.params import TurnParams
from croprow_ros1.control.state_machine import RowState
from croprow_ros1.sim.field import Field
from croprow_ros1.sim.loop import make_perception
from croprow_ros1.sim.render import Camera, Renderer
from croprow_ros1.sim.scenario import scenario_from_dict


def scanned_row(radius: float, lateral: float = 0.0, heading_deg: float = 0.0):
    """The nodes' scan on the true label of a field bent by ``radius`` [m] (+ left), the robot
    2 m along the central row, ``lateral`` [m] off it and turned ``heading_deg``; and the
    camera."""
    sc = scenario_from_dict({"field": {"curvature_radius": radius, "row_length": 10.0}})
    fld = Field(sc.field, seed=0)
    cam = Camera(sc.camera)
    pose = fld.start_pose(lateral, math.radians(heading_deg), 2.0)
    det = make_perception("oracle").process_mask(Renderer(fld, cam, seed=0).label(pose))
    assert det.valid
    return det, cam


@pytest.mark.parametrize("radius", [40.0, -40.0, 25.0, -25.0])
def test_a_bent_rows_chord_is_what_the_bend_predicts(radius):
    det, cam = scanned_row(radius)
    lat, head = row_in_base_link(det, cam.scan_intrinsics, cam.mounting)
    bias = bent_row_reading(1.0 / radius, det, cam.scan_intrinsics, cam.mounting)
    # read straight, the robot on the row is outside the entry box (3 cm / 2 deg) ...
    tp = TurnParams()
    assert abs(lat) > tp.entry_max_lateral or abs(math.degrees(head)) > tp.entry_max_heading_deg
    assert math.copysign(1.0, head) == math.copysign(1.0, radius)   # turned towards the bend
    # ... and the bend explains most of the reading: the robot is inside the box (the scan's
    # refit within 4 px of its first line keeps the chord a little straighter than the least
    # squares line of the model: 85 % of it at R 40, 70-80 % at R 25)
    e_lat, e_head = lat - bias[0], head - bias[1]
    assert abs(e_lat) <= 0.4 * abs(lat) and abs(e_head) <= 0.4 * abs(head)
    assert abs(e_lat) <= tp.entry_max_lateral
    assert abs(math.degrees(e_head)) <= tp.entry_max_heading_deg
    assert bent_row_reading(0.0, det, cam.scan_intrinsics, cam.mounting) == pytest.approx(
        (0.0, 0.0), abs=1e-9)


def test_an_offset_robot_on_a_bent_row_reads_its_offset_once_the_bend_is_taken_out():
    det, cam = scanned_row(40.0, lateral=-0.06, heading_deg=-2.5)
    lat, head = row_in_base_link(det, cam.scan_intrinsics, cam.mounting)
    bias = bent_row_reading(1.0 / 40.0, det, cam.scan_intrinsics, cam.mounting)
    assert lat - bias[0] == pytest.approx(0.06, abs=0.015)        # the row lies left of it
    assert math.degrees(head - bias[1]) == pytest.approx(2.5, abs=0.6)


def test_the_target_row_bends_the_other_way_about_the_same_centre():
    sm = World(rows=2).sm
    assert sm._next_row_curvature(1) == 0.0                       # no exit yet
    sm.exit_line = RowLine(0.0, 0.0, 0.0, 1.0 / 40.0, 2.0)          # a left bend, R 40 m
    assert sm._next_row_curvature(1) == pytest.approx(-1.0 / 39.5)  # nearer the centre
    assert sm._next_row_curvature(-1) == pytest.approx(-1.0 / 40.5)
    sm.exit_line = RowLine(0.0, 0.0, 0.0, -1.0 / 40.0, 2.0)
    assert sm._next_row_curvature(1) == pytest.approx(1.0 / 40.5)
    sm.exit_line = RowLine(0.0, 0.0, 0.0, 1.0 / 0.4, 0.5)           # the centre within a row
    assert sm._next_row_curvature(1) == 0.0
    sm.exit_line = RowLine(0.0, 0.0, 0.0)
    assert sm._next_row_curvature(1) == 0.0


def acquire_bent_row(kappa: float, det, seconds: float = 3.0) -> World:
    """A field world in ACQUIRING with the target row expected bent by ``kappa``, shown the
    bent row's scanned line ``det`` for up to ``seconds``."""
    w = World(rows=2)
    w.to_turning()
    w.until(RowState.ACQUIRING, headland)
    w.sm.reacquisition.target_kappa = kappa
    t_end = w.t + seconds
    while w.sm.state == RowState.ACQUIRING and w.t < t_end:
        w.tick(det)
    return w


def test_a_bent_target_row_is_entered_only_when_read_as_bent():
    det, _ = scanned_row(-40.0)                # driven back, the R 40 m left bend bends right
    w = acquire_bent_row(0.0, det)
    assert w.sm.state == RowState.ACQUIRING    # read straight: never aligned (in the field:
    assert w.sm.reacquisition.locked           # HALTED after acquire_distance), vision steers
    w = acquire_bent_row(-1.0 / 40.0, det)
    assert w.sm.state == RowState.FOLLOWING
    assert "read as bent R -40 m" in w.sm.reason
    w = acquire_bent_row(1.0 / 40.0, det)      # read as bent the other way: no entry either
    assert w.sm.state == RowState.ACQUIRING
