"""Where the package's data lives (models/, config/): the ROS share directory, else the source tree.

Installed (``catkin_make install``, a Debian package, robot_upstart), ``croprow_ros1`` is a
Python package under ``lib/python3/dist-packages`` and its data under
``share/croprow_ros1``; in a checkout (devel space or plain ``PYTHONPATH``) both are the
repository. The share directory comes from rospkg (``ROS_PACKAGE_PATH``, set by any
``setup.bash``), else from catkin's ``CMAKE_PREFIX_PATH`` workspaces, else the source tree
two levels above this file. No rospy import: rospkg and catkin are plain Python modules.
``CROPROW_SHARE_DIR`` overrides all three (a model on a data partition, tests).
"""

from __future__ import annotations

import os
from pathlib import Path

PACKAGE = "croprow_ros1"
#: The int8 model's file name in a model folder (``croprow quantize``, written by `croprow train`).
INT8_ONNX = "model_int8.onnx"
#: The model the project ships, relative to the share directory: the int8 version of the trained
#: network (the float one, model.onnx, lies beside it).
DEFAULT_MODEL_RELPATH = Path("models") / "unet16" / INT8_ONNX
SOURCE_ROOT = Path(__file__).resolve().parents[1]


def _rospkg_path() -> Path | None:
    try:
        import rospkg  # lazy: optional; the library runs without ROS

        return Path(rospkg.RosPack().get_path(PACKAGE))
    except Exception:  # rospkg missing, package not on ROS_PACKAGE_PATH
        return None


def _cmake_prefix_share() -> Path | None:
    for prefix in os.environ.get("CMAKE_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            share = Path(prefix) / "share" / PACKAGE
            if (share / "package.xml").is_file():
                return share
    return None


def share_candidates() -> list[Path]:
    """Directories searched for package data, in order (existing ones only, no duplicates)."""
    found: list[Path] = []
    env = os.environ.get("CROPROW_SHARE_DIR")
    for cand in (Path(env) if env else None, _rospkg_path(), _cmake_prefix_share(), SOURCE_ROOT):
        if cand is not None and cand.is_dir() and cand.resolve() not in [f.resolve() for f in found]:
            found.append(cand)
    return found


def find_data(relpath: str | Path) -> Path:
    """The first share candidate holding ``relpath``; FileNotFoundError listing where it looked."""
    cands = share_candidates()
    for base in cands:
        path = base / relpath
        if path.exists():
            return path
    looked = ", ".join(str(c / relpath) for c in cands) or "(no share directory found)"
    raise FileNotFoundError(f"{relpath} not found in the croprow_ros1 share directory: looked in {looked}")


def default_model() -> Path:
    """The shipped ONNX model (share/croprow_ros1/models/unet16/model_int8.onnx or the checkout's)."""
    return find_data(DEFAULT_MODEL_RELPATH)
