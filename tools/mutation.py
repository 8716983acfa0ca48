#!/usr/bin/env python3
"""Mutation testing of the core modules with mutmut (outside CI: CPU-heavy, minutes per module).

    tools/mutation.py [MODULE ...]       # default: every module below; one process each
    tools/mutation.py --list

For each module: a scratch copy of the tree in .mutation/<module>/ (git-ignored),
a setup.cfg [mutmut] section that mutates only that file, `mutmut run --max-children 1`, and the
kill rate (killed / (killed + survived + no tests); timeouts and segfaults count as killed)
printed and written to .mutation/<module>/result.json; the surviving mutants are listed with `mutmut show`.
"No tests" mutants: mutmut maps tests to a function by calling it in a test, so a function that
runs only at import (a module-level table) gets none, and mutmut never runs its mutants (its
forked workers import the module before a mutant is chosen). This tool runs each of them once
more, in a fresh pytest process with MUTANT_UNDER_TEST set before the import (mutmut's own
switch, so the import builds the mutated table), over the module's tests (fastest files first,
-x): a failing run is counted as killed "from import", a passing one as survived; result.json
lists them apart (`import_time`) and the printed line says how many were counted so
(--no-import-run: they stay survivors). A clean run in the same way must pass first.
Before mutmut runs in an existing scratch copy, a mutated file left empty or cut short by a run
that was stopped while mutmut wrote it (mutmut sees it newer than the source and would use it
as it is) is removed, so that mutmut writes it again; its results (the .meta file) are kept.
The unit tests run as in run_tests.sh (CROPROW_REQUIRE_ROS/VISP set); the catkin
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
import ast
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
                       'test/unit/control/test_entry_bent_row.py',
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
    'reacquisition': ('croprow_ros1/control/reacquisition.py',
                      ['test/unit/control/test_reacquisition.py',
                       'test/unit/control/test_entry_bent_row.py',
                       'test/unit/control/test_state_machine_field.py',
                       'test/unit/control/test_state_machine_field_rules.py']),
    'row_jump': ('croprow_ros1/control/row_jump.py',
                 ['test/unit/control/test_row_parts.py', 'test/unit/control/test_row_jump.py']),
    'turn_in': ('croprow_ros1/control/turn_in.py',
                ['test/unit/control/test_row_parts.py', 'test/unit/control/test_acquisition.py']),
    'row_memory': ('croprow_ros1/control/row_memory.py',
                   ['test/unit/control/test_row_parts.py', 'test/unit/control/test_exit_line.py',
                    'test/unit/control/test_exit_curve.py', 'test/unit/control/test_exit_rules.py',
                    'test/unit/control/test_state_machine_bend.py',
                    'test/unit/control/test_exit_bend_evidence.py',
                    'test/unit/control/test_exit_line_after_abort.py',
                    'test/unit/control/test_exit_long_row.py',
                    'test/unit/control/test_exit_followed_row.py',
                    'test/unit/control/test_exit_direction_rules.py']),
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


def _top_level_names(text: str) -> set[str]:
    return {n.name for n in ast.parse(text).body
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))}


def repair_mutants(work: Path) -> list[str]:
    """Remove the files of ``work``/mutants/ that a stopped mutmut left broken: empty while the
    source is not, not Python, or missing a top-level function or class of the source (cut
    short). mutmut copies or mutates a missing file again on its next run and keeps the results
    of its unchanged functions (the .meta file stays). Returns the removed paths."""
    removed = []
    for src in sorted((work / 'croprow_ros1').rglob('*.py')):
        rel = src.relative_to(work)
        dst = work / 'mutants' / rel
        if not dst.is_file():
            continue
        source = src.read_text()
        text = dst.read_text()
        try:
            broken = (not text.strip() and source.strip() != '') or \
                not _top_level_names(source) <= _top_level_names(text)
        except SyntaxError:
            broken = True
        if broken:
            dst.unlink()
            removed.append(str(rel))
    return removed


#: pytest's exit codes: 0 all passed, 1 a test failed, 2 interrupted (a collection error: the
#: module did not import), 3 internal error, 4 usage error, 5 no test collected
IMPORT_STATUS = {0: 'survived', 1: 'killed', 2: 'killed', 3: 'killed'}


def _test_files_fastest_first(work: Path, tests: list[str]) -> list[str]:
    """The test files under ``tests`` ordered by their summed duration in mutmut's stats (the
    fastest first, as mutmut orders them), then ``tests`` themselves, so that files the stats do
    not know (added since) run too (pytest skips a file given twice); ``tests`` as they are
    without stats."""
    stats = work / 'mutants' / 'mutmut-stats.json'
    if not stats.is_file():
        return list(tests)
    per_file: dict[str, float] = {}
    for test_id, seconds in json.loads(stats.read_text()).get('duration_by_test', {}).items():
        f = test_id.split('::', 1)[0]
        if any(f == t or f.startswith(t.rstrip('/') + '/') for t in tests):
            per_file[f] = per_file.get(f, 0.0) + float(seconds)
    known = sorted(per_file, key=lambda f: (per_file[f], f))
    return known + [t for t in tests if t not in per_file]


def run_from_import(work: Path, mutants: list[str], tests: list[str], env: dict,
                    timeout: float = 1800.0) -> dict[str, str]:
    """Each of ``mutants`` ("no tests" to mutmut) against ``tests`` in a fresh pytest process in
    ``work``/mutants with MUTANT_UNDER_TEST set from the start: 'killed' (a test failed or the
    module did not import), 'timeout', 'survived', or 'not run' (no test collected, a usage
    error). Raises SystemExit when the clean run (no mutant) does not pass."""
    if not mutants:
        return {}
    cwd = work / 'mutants'
    files = _test_files_fastest_first(work, tests)
    run_env = dict(env, PYTHONPATH=os.pathsep.join(
        p for p in (str(cwd), env.get('PYTHONPATH', '')) if p))
    cmd = [sys.executable, '-m', 'pytest', '-x', '-q', '-p', 'no:cacheprovider', *files]

    def run(name: str) -> int | None:
        try:
            return subprocess.run(cmd, cwd=cwd, env=dict(run_env, MUTANT_UNDER_TEST=name),
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                  timeout=timeout, check=False).returncode
        except subprocess.TimeoutExpired:
            return None

    clean = run('')   # the empty name matches no mutant: every function is the original
    if clean != 0:
        raise SystemExit(f'the clean run from import failed (pytest exit {clean}) in {cwd}: '
                         'the "no tests" mutants cannot be judged')
    out = {}
    for name in mutants:
        rc = run(name)
        out[name] = 'timeout' if rc is None else IMPORT_STATUS.get(rc, 'not run')
    return out


def run_module(name: str, tests: list[str] | None = None, root: Path = ROOT,
               out: Path = ROOT / '.mutation', import_run: bool = True) -> dict:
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
    return _write_result(name, path, tests, work, env, import_run)


def _counts(work: Path, env: dict) -> tuple[dict, list, list]:
    mutmut = [sys.executable, '-m', 'mutmut']
    out = subprocess.run([*mutmut, 'results', '--all', 'true'], cwd=work, env=env,
                         capture_output=True, text=True, check=False).stdout
    counts: dict[str, int] = {}
    survivors, no_tests = [], []
    for line in out.splitlines():
        m = STATUS.match(line)
        if m:
            counts[m.group(2)] = counts.get(m.group(2), 0) + 1
            if m.group(2) in ('survived', 'no tests'):
                survivors.append(m.group(1))
            if m.group(2) == 'no tests':
                no_tests.append(m.group(1))
    return counts, survivors, no_tests


def rerun_survivors(name: str, root: Path = ROOT, out: Path = ROOT / '.mutation',
                    import_run: bool = True) -> dict:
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
    _report_repairs(work)
    env = _env()
    with (work / 'mutmut.log').open('a') as f:
        subprocess.run([sys.executable, '-m', 'mutmut', 'run', '--max-children', '1',
                        *old['survivors']], cwd=work, env=env, stdout=f,
                       stderr=subprocess.STDOUT, check=False)
    return _write_result(name, path, tests, work, env, import_run)


def _report_repairs(work: Path) -> None:
    for rel in repair_mutants(work):
        print(f'{work.name}: mutants/{rel} was empty or cut short (a stopped run): removed, '
              'mutmut writes it again', flush=True)


def update_module(name: str, root: Path = ROOT, out: Path = ROOT / '.mutation',
                  import_run: bool = True) -> dict:
    """Re-measure ``name`` after its source changed, in the scratch copy of its last run:
    mutmut's own incremental run (a function whose source hash changed has its mutants made
    and tested again, with mutmut's test map of the last run; the results of unchanged
    functions stand), then every survivor against the current tests (``rerun_survivors``)."""
    path, _ = MODULES[name]
    work = out / name
    setup = (work / 'setup.cfg').read_text()
    _copy_tree(root, work)
    (work / 'setup.cfg').write_text(setup)  # unchanged: a changed setup.cfg resets every result
    _report_repairs(work)
    env = _env()
    with (work / 'mutmut.log').open('a') as f:
        subprocess.run([sys.executable, '-m', 'mutmut', 'run', '--max-children', '1'], cwd=work,
                       env=env, stdout=f, stderr=subprocess.STDOUT, check=False)
    _write_result(name, path, json.loads((work / 'result.json').read_text())['tests'], work, env,
                  import_run=False)
    return rerun_survivors(name, root, out, import_run)


def import_only(name: str, out: Path = ROOT / '.mutation') -> dict:
    """Count the last run's "no tests" mutants of ``name`` from import (``run_from_import``)
    without running mutmut again (its results stand)."""
    path, _ = MODULES[name]
    work = out / name
    tests = json.loads((work / 'result.json').read_text())['tests']
    return _write_result(name, path, tests, work, _env(), True)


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


def _write_result(name: str, path: str, tests: list, work: Path, env: dict,
                  import_run: bool = False) -> dict:
    counts, survivors, no_tests = _counts(work, env)
    # "no tests" run from import: only those a test run killed count as killed
    from_import = run_from_import(work, no_tests, tests, env) if import_run else {}
    return _result(name, path, tests, work, env, counts, survivors, from_import)


def kill_rate(counts: dict, from_import: dict) -> tuple[int, int]:
    """(killed, total) of mutmut's ``counts`` and the "no tests" mutants run from import: a
    timeout or a segfault (the mutated code hung or crashed the test process) is detected and
    counts as killed; a "no tests" mutant counts as killed only where its run from import
    failed, else (survived, not run, never run) as a survivor."""
    killed = counts.get('killed', 0) + counts.get('timeout', 0) + counts.get('segfault', 0)
    killed += sum(1 for s in from_import.values() if s in ('killed', 'timeout'))
    total = (counts.get('killed', 0) + counts.get('timeout', 0) + counts.get('segfault', 0)
             + counts.get('survived', 0) + counts.get('no tests', 0))
    return killed, total


def _result(name: str, path: str, tests: list, work: Path, env: dict, counts: dict,
            survivors: list, from_import: dict) -> dict:
    killed, total = kill_rate(counts, from_import)
    survivors = [s for s in survivors if from_import.get(s) not in ('killed', 'timeout')]
    result = {'module': name, 'file': path, 'tests': tests, 'counts': counts, 'killed': killed,
              'total': total, 'kill_rate': round(killed / total, 4) if total else None,
              'import_time': from_import, 'survivors': survivors}
    (work / 'survivors.diff').write_text(_show(survivors, work, env))
    (work / 'result.json').write_text(json.dumps(result, indent=1))
    return result


def summary(r: dict) -> str:
    """The printed line: the kill rate, mutmut's counts and, where "no tests" mutants were run
    from import, how many of the killed were counted so."""
    rate = 'n/a' if r['kill_rate'] is None else f"{100 * r['kill_rate']:.1f} %"
    line = f"{r['module']:14s} {r['killed']:4d} / {r['total']:4d} killed = {rate}  {r['counts']}"
    imp = r.get('import_time') or {}
    if imp:
        k = sum(1 for s in imp.values() if s in ('killed', 'timeout'))
        line += (f'  ("no tests" run from import: {k} of {len(imp)} killed, counted above; '
                 f'{len(imp) - k} survivors)')
    return line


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
    ap.add_argument('--no-import-run', action='store_true',
                    help='leave the "no tests" mutants survivors (no run from import)')
    ap.add_argument('--import-only', action='store_true',
                    help='only run the last run\'s "no tests" mutants from import and count again')
    args = ap.parse_args(argv)
    imp = not args.no_import_run
    if args.list:
        print('\n'.join(f'{k}: {v[0]}  ({" ".join(v[1])})' for k, v in MODULES.items()))
        return 0
    for name in args.modules or list(MODULES):
        if args.import_only:
            r = import_only(name, args.out.resolve())
        elif args.update:
            r = update_module(name, args.root.resolve(), args.out.resolve(), imp)
        elif args.survivors:
            r = rerun_survivors(name, args.root.resolve(), args.out.resolve(), imp)
        else:
            r = run_module(name, args.tests, args.root.resolve(), args.out.resolve(), imp)
        print(summary(r), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
