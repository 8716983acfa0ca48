"""Shared fixtures: paths to the CRDLD images copied into test/fixtures (never ../shared)."""

from __future__ import annotations

import importlib
import os
import sys
from pathlib import Path

import pytest

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"

# Hypothesis checks values, not speed: its default 200 ms deadline per example failed
# test_plaw's bounded-twist property on the shared 2-core machine under load (one example took
# 1155 ms, "FlakyFailure ... DeadlineExceeded"). Tests that set their own deadline keep it.
try:
    from hypothesis import settings as _hyp_settings

    _hyp_settings.register_profile("croprow", deadline=None)
    _hyp_settings.load_profile("croprow")
except ImportError:  # the py38 runtime check runs without hypothesis
    pass


def _import_visp():
    """The ViSP module (croprow_visp_servo, built by catkin), or a skip; a failure under
    CROPROW_REQUIRE_VISP=1."""
    try:
        import croprow_visp_servo
    except ImportError as exc:
        if os.environ.get("CROPROW_REQUIRE_VISP") == "1":
            pytest.fail(f"croprow_visp_servo not importable: {exc}")
        pytest.skip("croprow_visp_servo not built (source .ws/devel/setup.bash)")
    return croprow_visp_servo


@pytest.fixture(scope="module")
def visp():
    """The ViSP module for a module of IBVS tests (``_import_visp``)."""
    return _import_visp()


@pytest.fixture
def need_visp():
    """``need_visp(law)``: for the IBVS law, the ViSP module (``_import_visp``: a skip, or a
    failure under CROPROW_REQUIRE_VISP=1); other laws need nothing."""
    def need(law: str = "ibvs"):
        return _import_visp() if law == "ibvs" else None
    return need


@pytest.fixture(scope="session")
def crdld_dir() -> Path:
    return FIXTURES / "crdld"


@pytest.fixture(scope="session")
def maize_dir() -> Path:
    return FIXTURES / "maize"


# ---- required modules: a missing one is a failure, not a skip --------------------------------
# run_tests.sh and CI set CROPROW_REQUIRE_ROS=1 and CROPROW_REQUIRE_VISP=1: there, the ROS Python
# modules (and this package's messages) and the ViSP servo module must import, and a test that
# would skip for want of one (pytest.importorskip, "not built") fails instead.
REQUIRED = {
    "CROPROW_REQUIRE_ROS": ("rospy", "rosgraph", "sensor_msgs.msg", "geometry_msgs.msg",
                            "std_srvs.srv", "diagnostic_msgs.msg", "diagnostic_updater",
                            "dynamic_reconfigure.server", "croprow_ros1.msg"),
    "CROPROW_REQUIRE_VISP": ("croprow_visp_servo",),
}
MISSING_MARKERS = ("could not import", "not built", "No module named")


def _required_envs() -> list[str]:
    return [env for env in REQUIRED if os.environ.get(env, "") not in ("", "0")]


def pytest_configure(config):
    missing = []
    for env in _required_envs():
        for name in REQUIRED[env]:
            try:
                importlib.import_module(name)
            except ImportError as exc:
                missing.append(f"{name} ({env}): {exc}")
    if missing:
        pytest.exit("required modules missing:\n  " + "\n  ".join(missing), returncode=1)


def _skip_reason(report) -> str:
    longrepr = report.longrepr
    if isinstance(longrepr, tuple) and len(longrepr) == 3:
        return str(longrepr[2])
    return str(longrepr)


def _fail_required_skip(report) -> None:
    if report.skipped and _required_envs():
        reason = _skip_reason(report)
        if any(m in reason for m in MISSING_MARKERS):
            report.outcome = "failed"
            report.longrepr = (f"skipped for a missing module although "
                               f"{'/'.join(_required_envs())} is set: {reason}")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    _fail_required_skip(outcome.get_result())


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    outcome = yield
    _fail_required_skip(outcome.get_result())


@pytest.fixture(autouse=True)
def _no_flush_to_zero_leak():
    """segmentation.train sets torch's process-wide flush-denormal mode (for speed); reset it
    after each test so that tests running later (hypothesis floats, IBVS) see IEEE arithmetic
    whatever the order."""
    yield
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_flush_denormal(False)
