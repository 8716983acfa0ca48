"""Import boundaries: rospy only in croprow_ros1.nodes; the runtime (nodes, CLI detect path)
never imports torch. Checked in a fresh interpreter, so that other tests' imports do not count."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[3] / 'croprow_ros1'
TRAINING = {'croprow_ros1.segmentation.train', 'croprow_ros1.segmentation.export',
            'croprow_ros1.segmentation.model', 'croprow_ros1.segmentation.dataset'}


def _modules(under: str) -> list[str]:
    out = []
    for path in sorted((PKG / under).rglob('*.py') if under else PKG.glob('*.py')):
        rel = path.relative_to(PKG.parent).with_suffix('')
        name = '.'.join(rel.parts)
        out.append(name[:-len('.__init__')] if name.endswith('.__init__') else name)
    return out


def _imported(modules: list[str]) -> set[str]:
    code = ('import importlib, json, sys\n'
            f'for m in {modules!r}:\n'
            '    importlib.import_module(m)\n'
            'print(json.dumps(sorted(k.split(".")[0] for k in sys.modules)))\n')
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                       timeout=120, cwd='/')
    assert r.returncode == 0, r.stderr
    return set(json.loads(r.stdout.splitlines()[-1]))


@pytest.mark.parametrize('under', ['', 'perception', 'evaluation', 'control', 'segmentation',
                                   'sim'])
def test_the_library_outside_nodes_never_imports_rospy(under):
    modules = [m for m in _modules(under) if m not in TRAINING and m != 'croprow_ros1.cli']
    assert modules
    assert 'rospy' not in _imported(modules)


def test_the_runtime_never_imports_torch():
    runtime = ['croprow_ros1.nodes.segmentation', 'croprow_ros1.nodes.row_detector',
               'croprow_ros1.nodes.controller', 'croprow_ros1.nodes.row_state_machine',
               'croprow_ros1.perception.pipeline', 'croprow_ros1.segmentation.infer',
               'croprow_ros1.cli']
    assert 'torch' not in _imported(runtime)
