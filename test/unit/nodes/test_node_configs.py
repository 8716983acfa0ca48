"""config/*.yaml comments, the rostest overlays and the launch files (the yaml values: test_paramdoc)."""

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

from croprow_ros1.nodes.controller import ControllerParams
from croprow_ros1.nodes.row_detector import RowDetectorParams
from croprow_ros1.nodes.row_state_machine import RowStateMachineParams
from croprow_ros1.nodes.segmentation import SegmentationParams

ROOT = Path(__file__).resolve().parents[3]
CONFIGS = {
    'segmentation.yaml': SegmentationParams,
    'row_detector.yaml': RowDetectorParams,
    'controller.yaml': ControllerParams,
    'row_state_machine.yaml': RowStateMachineParams,
}
SCRIPTS = {'segmentation_node', 'row_detector_node', 'controller_node', 'row_state_machine_node'}


@pytest.mark.parametrize('name', sorted(CONFIGS))
def test_every_config_key_is_commented_with_a_unit(name):
    lines = (ROOT / 'config' / name).read_text().splitlines()
    for i, line in enumerate(lines):
        if line and not line.startswith((' ', '#')) and ':' in line:
            block = [line] + [lines[j] for j in range(max(0, i - 3), i)]
            assert any('[' in b and ']' in b for b in block), f'{name}: no unit for {line!r}'


#: the rostests' overlays on config/row_state_machine.yaml (loaded after it)
OVERLAYS = ('pipeline_state_machine.yaml', 'sim_state_machine.yaml', 'sim_field_state_machine.yaml')


def test_every_state_machine_overlay_is_listed():
    assert set(OVERLAYS) == {p.name for p in (ROOT / 'test/rostest').glob('*_state_machine.yaml')}


@pytest.mark.parametrize('name', OVERLAYS)
def test_rostest_overlay_holds_only_changed_keys(name):
    """A rostest loads config/row_state_machine.yaml, then its overlay: it may hold only known
    keys, each with a value that differs from the config's."""
    overlay = yaml.safe_load((ROOT / 'test/rostest' / name).read_text())
    base = yaml.safe_load((ROOT / 'config/row_state_machine.yaml').read_text())
    assert overlay and set(overlay) <= set(base)
    assert all(overlay[k] != base[k] for k in overlay), 'an overlay key repeats the config'
    RowStateMachineParams.from_dict({**base, **overlay})


def test_scripts_are_two_line_wrappers():
    for name in SCRIPTS:
        path = ROOT / 'scripts' / name
        text = path.read_text()
        assert text.startswith('#!/usr/bin/env python3') and 'main()' in text
        assert path.stat().st_mode & 0o111, f'{name} is not executable'
    cmake = (ROOT / 'CMakeLists.txt').read_text()
    assert all(f'scripts/{n}' in cmake for n in SCRIPTS)


def test_pipeline_launch_runs_the_four_nodes_with_the_args():
    root = ET.parse(ROOT / 'launch' / 'croprow_pipeline.launch').getroot()
    args = {a.get('name'): a.get('default') for a in root.iter('arg')}
    assert args['image'] == '/camera/color/image_raw' and args['cmd_vel'] == '/cmd_vel'
    assert {'ns', 'camera_info', 'law', 'model'} <= set(args)
    nodes = {n.get('type'): n for n in root.iter('node') if n.get('pkg') == 'croprow_ros1'}
    assert set(nodes) == SCRIPTS
    # rviz:=true and record:=true add rviz and rosbag record, off by default
    tools = {n.get('type'): n for n in root.iter('node') if n.get('pkg') in ('rviz', 'rosbag')}
    assert tools['rviz'].get('if') == '$(arg rviz)' and tools['record'].get('if') == '$(arg record)'
    assert args['rviz'] == args['record'] == 'false'
    assert 'croprow.rviz' in tools['rviz'].get('args')
    for node in nodes.values():
        for rosparam in node.iter('rosparam'):
            cfg = rosparam.get('file')
            assert cfg.startswith('$(arg ')
            default = args[cfg[len('$(arg '):-1]]
            assert (ROOT / default.replace('$(find croprow_ros1)/', '')).is_file()
    sm = nodes['row_state_machine_node']
    assert {r.get('from'): r.get('to') for r in sm.iter('remap')} == {
        'cmd_vel': '$(arg cmd_vel)', 'odom': '$(arg odom)', 'camera_info': '$(arg camera_info)'}


def _launch_nodes(launch, argv):
    """The nodes roslaunch itself would start from ``launch`` with ``argv`` (name:=value)."""
    import sys

    roslaunch_config = pytest.importorskip('roslaunch.config')
    if not os.environ.get('ROS_PACKAGE_PATH'):
        pytest.skip('needs the catkin devel space (source tools/env.sh)')
    saved = sys.argv
    sys.argv = ['roslaunch', *argv]
    try:
        cfg = roslaunch_config.load_config_default([str(ROOT / 'launch' / launch)], None)
    finally:
        sys.argv = saved
    return {n.name: n for n in cfg.nodes}


@pytest.mark.parametrize('launch', ['croprow_pipeline.launch', 'row_detector.launch'])
def test_every_node_respawns_by_default(launch):
    nodes = _launch_nodes(launch, [])
    assert nodes and all(n.respawn and n.respawn_delay == 1.0 for n in nodes.values()), nodes
    off = _launch_nodes(launch, ['respawn:=false'])
    assert not any(n.respawn for n in off.values())


def test_required_overrides_respawn():
    """roslaunch refuses respawn together with required (the rostests' fail-fast mode)."""
    nodes = _launch_nodes('croprow_pipeline.launch', ['required:=true'])
    assert all(n.required and not n.respawn for n in nodes.values())
