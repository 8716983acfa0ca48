"""croprow_ros1.paths: package data from the share directory, the checkout as the fallback."""

from pathlib import Path

import pytest

from croprow_ros1 import paths
from croprow_ros1.segmentation import infer


def test_default_model_in_checkout():
    model = paths.default_model()
    assert model.is_file() and model.name == 'model_int8.onnx'
    assert infer.default_model() == model
    assert infer.DEFAULT_MODEL == model


def test_share_dir_override_wins(tmp_path, monkeypatch):
    (tmp_path / 'models' / 'unet16').mkdir(parents=True)
    onnx = tmp_path / 'models' / 'unet16' / 'model_int8.onnx'
    onnx.write_bytes(b'x')
    monkeypatch.setenv('CROPROW_SHARE_DIR', str(tmp_path))
    assert paths.share_candidates()[0] == tmp_path
    assert paths.default_model() == onnx


def test_installed_layout_found_through_cmake_prefix_path(tmp_path, monkeypatch):
    share = tmp_path / 'share' / 'croprow_ros1'
    (share / 'models' / 'unet16').mkdir(parents=True)
    (share / 'package.xml').write_text('<package/>')
    (share / 'models' / 'unet16' / 'model_int8.onnx').write_bytes(b'x')
    monkeypatch.delenv('CROPROW_SHARE_DIR', raising=False)
    monkeypatch.setenv('ROS_PACKAGE_PATH', str(tmp_path / 'nothing'))
    monkeypatch.setenv('CMAKE_PREFIX_PATH', str(tmp_path))
    monkeypatch.setattr(paths, 'SOURCE_ROOT', tmp_path / 'no_checkout')
    assert paths.default_model() == share / 'models' / 'unet16' / 'model_int8.onnx'


def test_missing_data_names_where_it_looked(tmp_path, monkeypatch):
    monkeypatch.setenv('CROPROW_SHARE_DIR', str(tmp_path))
    with pytest.raises(FileNotFoundError, match=str(Path(tmp_path) / 'models')):
        paths.find_data(Path('models') / 'none' / 'model.onnx')
