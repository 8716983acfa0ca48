#!/usr/bin/env python3
"""Mutation testing of the core modules with mutmut (outside CI: CPU-heavy, minutes per module).

    tools/mutation.py [MODULE ...]       # default: every module below; one process each
    tools/mutation.py --list

For each module: a scratch copy of the tree in .mutation/<module>/ (git-ignored),
a setup.cfg [mutmut] section that mutates only that file, `mutmut run --max-children 1`, and the
kill rate (killed / (killed + survived); timeouts and segfaults count as killed, "no tests"
as survived)
printed and written to .mutation/<module>/result.json; the surviving mutants are listed with
`mutmut show`. The unit tests run as in run_tests.sh (CROPROW_REQUIRE_ROS/VISP set); the catkin
devel space (messages, cfg, ViSP module) is reached through CROPROW_DEVEL_PYTHON (HOOK below).
A baseline of an older commit: git archive COMMIT | tar -x -C DIR; tools/mutation.py --root DIR.
After adding tests, ``--survivors`` re-runs only the surviving mutants of the last run of an
unchanged module against the tree's current tests (the scratch copy's tests are refreshed and
mutmut's test-to-function map is rebuilt, so new tests are run) and counts the module again:
minutes instead of the whole run.
Needs `source tools/env.sh` and mutmut (requirements-dev.txt).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: test/conftest.py of the scratch copy: the mutated copy of the package shadows the catkin devel
#: space, so its generated modules (croprow_ros1.msg, .cfg) are added to the package's path;
#: torch's process-wide flush-denormal mode (set by segmentation.train) is reset after each test.
HOOK = '''import os
import sys

import pytest

if os.environ.get("CROPROW_DEVEL_PYTHON"):
    import croprow_ros1

    _devel = os.path.join(os.environ["CROPROW_DEVEL_PYTHON"], "croprow_ros1")
    if _devel not in croprow_ros1.__path__:
        croprow_ros1.__path__.append(_devel)
    sys.path.append(os.environ["CROPROW_DEVEL_PYTHON"])


@pytest.fixture(autouse=True)
def _reset_flush_denormal():
    yield
    if "torch" in sys.modules:
        sys.modules["torch"].set_flush_denormal(False)
'''
#: module -> (file, the unit tests that exercise it; the closed-loop simulations are left out:
#: they take minutes per mutant and assert the same laws more coarsely)
MODULES = {
    'scan': ('croprow_ros1/perception/scan.py',
             ['test/unit/perception', 'test/unit/nodes/test_row_detector_node.py']),
    'eor': ('croprow_ros1/perception/eor.py',
            ['test/unit/perception', 'test/unit/nodes/test_row_detector_node.py']),
    'metric': ('croprow_ros1/evaluation/metric.py',
               ['test/unit/evaluation', 'test/unit/test_cli.py']),
    'ground_truth': ('croprow_ros1/evaluation/ground_truth.py',
                     ['test/unit/evaluation', 'test/unit/segmentation/test_pseudo.py']),
    'plaw': ('croprow_ros1/control/plaw.py',
             ['test/unit/control/test_plaw.py', 'test/unit/nodes/test_controller_node.py']),
    'twist': ('croprow_ros1/control/twist.py',
              ['test/unit/control/test_plaw.py', 'test/unit/control/test_state_machine.py']),
    'exit': ('croprow_ros1/control/exit.py',
             ['test/unit/control/test_state_machine.py', 'test/unit/control/test_exit_hold.py',
              'test/unit/control/test_exit_line.py', 'test/unit/control/test_exit_curve.py',
              'test/unit/control/test_exit_rules.py',
              'test/unit/control/test_exit_past_end.py',
              'test/unit/control/test_exit_bend_evidence.py',
              'test/unit/control/test_exit_direction_rules.py',
              'test/unit/control/test_state_machine_inputs.py']),
    'ibvs': ('croprow_ros1/control/ibvs.py',
             ['test/unit/control/test_ibvs.py', 'test/unit/control/test_ibvs_rules.py',
              'test/unit/nodes/test_controller_node.py',
              'test/unit/nodes/test_controller_ibvs_problem.py']),
    'ground': ('croprow_ros1/control/ground.py',
               ['test/unit/control/test_ground.py', 'test/unit/control/test_ground_rules.py',
                'test/unit/control/test_exit_past_end.py', 'test/unit/control/test_exit_line.py',
                'test/unit/control/test_exit_curve.py', 'test/unit/control/test_exit_rules.py',
                'test/unit/control/test_headland_turn.py']),
    'headland_turn': ('croprow_ros1/control/headland_turn.py',
                      ['test/unit/control/test_headland_turn.py',
                       'test/unit/control/test_headland_turn_rules.py',
                       'test/unit/control/test_state_machine_field.py',
                       'test/unit/control/test_state_machine_field_rules.py',
                       'test/unit/nodes/test_row_state_machine_node.py']),
    'tracking': ('croprow_ros1/perception/tracking.py',
                 ['test/unit/perception/test_tracking.py',
                  'test/unit/perception/test_tracking_rules.py',
                  'test/unit/perception/test_tracking_established.py',
                  'test/unit/nodes/test_row_detector_node.py']),
    # test_curved.py is left out: its rendered fields take ~1 min per run (minutes per mutant);
    # test_curved_rules.py holds the module's rules on drawn masks
    'curved': ('croprow_ros1/perception/curved.py',
               ['test/unit/perception/test_curved_rules.py',
                'test/unit/perception/test_tracking.py',
                'test/unit/nodes/test_row_detector_node.py']),
    'state_machine': ('croprow_ros1/control/state_machine.py',
                      ['test/unit/control/test_state_machine.py',
                       'test/unit/control/test_state_machine_field.py',
                       'test/unit/control/test_state_machine_rules.py',
                       'test/unit/control/test_state_machine_field_rules.py',
                       'test/unit/control/test_state_machine_inputs.py',
                       'test/unit/control/test_exit_hold.py',
                       'test/unit/control/test_exit_line.py',
                       'test/unit/control/test_exit_curve.py',
                       'test/unit/control/test_exit_rules.py',
                       'test/unit/control/test_state_machine_bend.py',
                       'test/unit/control/test_exit_past_end.py',
                       'test/unit/control/test_exit_bend_evidence.py',
                       'test/unit/control/test_state_machine_contract.py',
                       'test/unit/nodes/test_row_state_machine_node.py']),
    'ros_image': ('croprow_ros1/nodes/ros_image.py', ['test/unit/nodes/test_ros_image.py',
                                                      'test/unit/nodes/test_ros_image_rules.py',
                                                      'test/unit/nodes/test_compressed_image.py']),
}
COPY = ('croprow_ros1', 'test', 'config', 'cfg', 'launch', 'docs', 'models', 'msg', 'rviz',
        'scripts', 'src', 'README.md', 'CMakeLists.txt', 'package.xml', 'setup.py')
STATUS = re.compile(r'^\s*(\S+): (killed|survived|no tests|timeout|suspicious|skipped|'
                    r'not checked|segfault|check was interrupted by user|caught by type check)\s*$')


def _copy_tree(root: Path, work: Path) -> None:
    """The package and what the tests read besides it (configs, docs, model, ...)."""
    for item in COPY:
        src, dst = root / item, work / item
        if dst.is_dir():
            shutil.rmtree(dst)
        if src.is_dir():
            shutil.copytree(src, dst, ignore=shutil.ignore_patterns('__pycache__'))
        elif src.is_file():
            shutil.copy2(src, dst)
    (work / 'test' / 'conftest.py').write_text(HOOK)


def _write_setup(work: Path, path: str, tests: list[str]) -> None:
    """mutmut's configuration: mutate only ``path``, run ``tests``."""
    (work / 'setup.cfg').write_text(
        '[mutmut]\nsource_paths=croprow_ros1\n'
        f'only_mutate={path}\n'
        'also_copy=\n' + ''.join(f'    {c}\n' for c in COPY if c != 'croprow_ros1') +
        'pytest_add_cli_args_test_selection=\n' + ''.join(f'    {t}\n' for t in tests) +
        'pytest_add_cli_args=-p no:cacheprovider -q -x\n')


def run_module(name: str, tests: list[str] | None = None, root: Path = ROOT,
               out: Path = ROOT / '.mutation') -> dict:
    path, default_tests = MODULES[name]
    tests = [t for t in (tests or default_tests) if (root / t).exists()]
    work = out / name
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    _copy_tree(root, work)
    _write_setup(work, path, tests)
    env = _env()
    with (work / 'mutmut.log').open('w') as f:
        subprocess.run([sys.executable, '-m', 'mutmut', 'run', '--max-children', '1'], cwd=work,
                       env=env, stdout=f, stderr=subprocess.STDOUT, check=False)
    return _write_result(name, path, tests, work, env)


def _counts(work: Path, env: dict) -> tuple[dict, list]:
    mutmut = [sys.executable, '-m', 'mutmut']
    out = subprocess.run([*mutmut, 'results', '--all', 'true'], cwd=work, env=env,
                         capture_output=True, text=True, check=False).stdout
    counts: dict[str, int] = {}
    survivors = []
    for line in out.splitlines():
        m = STATUS.match(line)
        if m:
            counts[m.group(2)] = counts.get(m.group(2), 0) + 1
            if m.group(2) in ('survived', 'no tests'):
                survivors.append(m.group(1))
    return counts, survivors


def rerun_survivors(name: str, root: Path = ROOT, out: Path = ROOT / '.mutation') -> dict:
    """Re-run the survivors of the last run of ``name`` against the current tests of ``root``."""
    path, default_tests = MODULES[name]
    work = out / name
    old = json.loads((work / 'result.json').read_text())
    if (work / path).read_bytes() != (root / path).read_bytes():
        raise SystemExit(f'{path} changed since the last run of {name}: run it in full')
    _copy_tree(root, work)  # the current tests and the rest of the package
    tests = sorted(set(old['tests']) | {t for t in default_tests if (root / t).exists()},
                   key=lambda t: (t not in old['tests'], t))
    _write_setup(work, path, tests)  # new test files of the module run too
    (work / 'mutants' / 'mutmut-stats.json').unlink(missing_ok=True)  # map the new tests too
    env = _env()
    with (work / 'mutmut.log').open('a') as f:
        subprocess.run([sys.executable, '-m', 'mutmut', 'run', '--max-children', '1',
                        *old['survivors']], cwd=work, env=env, stdout=f,
                       stderr=subprocess.STDOUT, check=False)
    return _write_result(name, path, tests, work, env)


def update_module(name: str, root: Path = ROOT, out: Path = ROOT / '.mutation') -> dict:
    """Re-measure ``name`` after its source changed, in the scratch copy of its last run:
    mutmut's own incremental run (a function whose source hash changed has its mutants made
    and tested again, with mutmut's test map of the last run; the results of unchanged
    functions stand), then every survivor against the current tests (``rerun_survivors``)."""
    path, _ = MODULES[name]
    work = out / name
    setup = (work / 'setup.cfg').read_text()
    _copy_tree(root, work)
    (work / 'setup.cfg').write_text(setup)  # unchanged: a changed setup.cfg resets every result
    env = _env()
    with (work / 'mutmut.log').open('a') as f:
        subprocess.run([sys.executable, '-m', 'mutmut', 'run', '--max-children', '1'], cwd=work,
                       env=env, stdout=f, stderr=subprocess.STDOUT, check=False)
    _write_result(name, path, json.loads((work / 'result.json').read_text())['tests'], work, env)
    return rerun_survivors(name, root, out)


def _env() -> dict:
    return dict(os.environ, OMP_NUM_THREADS='1', CROPROW_REQUIRE_ROS='1',
                CROPROW_REQUIRE_VISP='1', MPLBACKEND='Agg',
                CROPROW_DEVEL_PYTHON=str(ROOT / '.ws/devel/lib/python3/dist-packages'))


#: `mutmut show` of many mutants in one process: a `mutmut show` process per mutant spends
#: ~2 s on imports on the loaded 2-core machine (7 min for 220 survivors; this: seconds)
SHOW_ALL = '''import sys
from mutmut.__main__ import show
for name in sys.argv[1:]:
    show.callback(name)
    print()
'''


def _show(mutants: list[str], work: Path, env: dict) -> str:
    """The diffs of ``mutants`` (``mutmut show``'s text), one process for all of them; one
    ``mutmut show`` per mutant when that fails (another mutmut version)."""
    if not mutants:
        return ''
    run = subprocess.run([sys.executable, '-c', SHOW_ALL, *mutants], cwd=work, env=env,
                         capture_output=True, text=True, check=False)
    if run.returncode == 0:
        return run.stdout
    return '\n'.join(subprocess.run([sys.executable, '-m', 'mutmut', 'show', m], cwd=work,
                                    env=env, capture_output=True, text=True, check=False).stdout
                     for m in mutants)


def _write_result(name: str, path: str, tests: list, work: Path, env: dict) -> dict:
    counts, survivors = _counts(work, env)
    # a timeout or a segfault (the mutated code hung or crashed the test process) is detected
    killed = counts.get('killed', 0) + counts.get('timeout', 0) + counts.get('segfault', 0)
    total = killed + counts.get('survived', 0) + counts.get('no tests', 0)
    result = {'module': name, 'file': path, 'tests': tests, 'counts': counts, 'killed': killed,
              'total': total, 'kill_rate': round(killed / total, 4) if total else None,
              'survivors': survivors}
    (work / 'survivors.diff').write_text(_show(survivors, work, env))
    (work / 'result.json').write_text(json.dumps(result, indent=1))
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('modules', nargs='*', help=f'default: {" ".join(MODULES)}')
    ap.add_argument('--tests', nargs='*', help='test paths to run (default: per module)')
    ap.add_argument('--root', type=Path, default=ROOT,
                    help='source tree to test (e.g. an exported older commit, for a baseline)')
    ap.add_argument('--out', type=Path, default=ROOT / '.mutation', help='scratch folder')
    ap.add_argument('--list', action='store_true')
    ap.add_argument('--survivors', action='store_true',
                    help='re-run only the last run\'s survivors (the module unchanged since)')
    ap.add_argument('--update', action='store_true',
                    help='after the module\'s source changed: re-test the changed functions in the '
                         'last run\'s scratch copy (mutmut incremental), then every survivor')
    args = ap.parse_args(argv)
    if args.list:
        print('\n'.join(f'{k}: {v[0]}  ({" ".join(v[1])})' for k, v in MODULES.items()))
        return 0
    for name in args.modules or list(MODULES):
        if args.update:
            r = update_module(name, args.root.resolve(), args.out.resolve())
        elif args.survivors:
            r = rerun_survivors(name, args.root.resolve(), args.out.resolve())
        else:
            r = run_module(name, args.tests, args.root.resolve(), args.out.resolve())
        rate = 'n/a' if r['kill_rate'] is None else f"{100 * r['kill_rate']:.1f} %"
        print(f"{name:14s} {r['killed']:4d} / {r['total']:4d} killed = {rate}  {r['counts']}",
              flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
