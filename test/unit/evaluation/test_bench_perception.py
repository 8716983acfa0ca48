"""`croprow bench --images`: the whole-pipeline benchmark runs the shipped model on real frames and
reports its figures with what they depend on (the machine's load, the CPU time per frame)."""

import json
import math

import pytest
from conftest import FIXTURES

from croprow_ros1.cli import main


def test_bench_perception_prints_rates_cpu_time_and_load(capsys, tmp_path):
    out = tmp_path / "bench.json"
    assert main(["bench", "--images", str(FIXTURES / "crdld" / "image"), "--n", "12",
                 "--threads", "1", "--json", str(out)]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    res = json.loads(out.read_text())
    assert res["n"] == 12 and res["threads"] == 1
    for key in ("segmentation_fps", "total_fps", "scan_ms", "total_ms", "total_cpu_ms"):
        assert math.isfinite(res[key]) and res[key] > 0, key
    # no comparison of timings across loops here: the load can change between them (speed is
    # the benchmark's to show, not a unit test's); only what must hold on any machine
    assert res["total_ms"] == pytest.approx(1e3 / res["total_fps"])
    # one thread: its CPU time per frame is about its wall time per frame or less, not 1000x
    assert res["total_cpu_ms"] < 5 * res["total_ms"]
    assert len(res["load_average"]) == 2 and all(v >= 0 for v in res["load_average"])
    assert f"total {res['total_fps']:.1f} frames/s" in line
    assert f"CPU {res['total_cpu_ms']:.1f} ms/frame" in line and "load average" in line
