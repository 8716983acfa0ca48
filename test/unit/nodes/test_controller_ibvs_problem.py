"""The IBVS law's reasons for a zero twist reach the controller node's "last problem" (its
/diagnostics warning): the ROS-free core RowController with control/ibvs.py's IbvsController."""

import math

from croprow_ros1.nodes.controller import ControllerParams, RowController
from croprow_ros1.perception.detection import RowDetection

ROW = RowDetection.from_points(280.0, 0.0, 330.0, 511.0, confidence=0.6)


def test_degenerate_row_reason_reaches_the_nodes_last_problem(visp):
    core = RowController(ControllerParams(law="ibvs", wait_for_camera_info=False,
                                          publish_on_invalid=True))
    assert core.compute(ROW).omega < 0.0 and core.last_problem == ""
    det = RowDetection.from_points(280.0, 0.0, 330.0, 511.0, confidence=0.6)
    det.bottom_x = math.nan
    assert tuple(core.compute(det)) == (0.0, 0.0)
    assert core.last_problem == "non-finite row"
    flat = RowDetection.from_points(100.0, 300.0, 400.0, 300.0, confidence=0.6)  # horizontal
    assert tuple(core.compute(flat)) == (0.0, 0.0)
    assert core.last_problem and core.last_problem != "non-finite row"  # the C++ reason
