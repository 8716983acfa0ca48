#!/usr/bin/env bash
# Python 3.8 runtime check (Ubuntu 20.04 / Noetic robots; run by run_tests.sh):
#  1. .venv-py38 from pyenv's 3.8 (CROPROW_PY38=/path/python3.8 overrides) with
#     requirements-py38-dev.txt (requirements-py38.txt + pytest/hypothesis/PyYAML);
#  2. every runtime module of croprow_ros1 (library, nodes, CLI; not the torch training code)
#     compiles and imports under 3.8;
#  3. the ROS-free unit tests pass under 3.8 (all of test/unit but test/unit/nodes, the ROS
#     wrappers; tests needing ViSP or torch skip there);
#  4. `croprow detect` on the fixture images gives the rows the 3.11 runtime gives (same model).
# Prints "PASS <name>" / "FAIL <name>" per check; exit 1 on a failure.
set -uo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$REPO"
V="$REPO/.venv-py38"
LOG="$REPO/.ws/test_results/py38"
mkdir -p "$LOG"
fails=0
result() { if [ "$2" -eq 0 ]; then echo "PASS $1"; else echo "FAIL $1 (logs: $LOG)"; fails=$((fails + 1)); fi; }

PY38="${CROPROW_PY38:-$(ls -d "${PYENV_ROOT:-$HOME/.pyenv}"/versions/3.8*/bin/python3.8 2>/dev/null | tail -n 1)}"
rc=0
if [ -z "$PY38" ] || ! "$PY38" -c 'import sys; assert sys.version_info[:2] == (3, 8)' 2>/dev/null; then
  echo "no Python 3.8 found (pyenv install 3.8, or set CROPROW_PY38)" > "$LOG/venv.log"; rc=1
fi
[ "$rc" -eq 0 ] && [ ! -x "$V/bin/python" ] && { "$PY38" -m venv "$V" > "$LOG/venv.log" 2>&1 || rc=1; }
stamp="$V/.stamp-py38.sha256"
want="$(cat requirements-py38.txt requirements-py38-dev.txt | sha256sum | cut -d' ' -f1)"
if [ "$rc" -eq 0 ] && [ "$want" != "$(cat "$stamp" 2>/dev/null || true)" ]; then
  "$V/bin/python" -m pip install --disable-pip-version-check -q -r requirements-py38-dev.txt \
    >> "$LOG/venv.log" 2>&1 && echo "$want" > "$stamp" || rc=1
fi
result py38_venv "$rc"
[ "$rc" -eq 0 ] || { tail -n 20 "$LOG/venv.log"; exit 1; }

export PYTHONPATH="$REPO" OMP_NUM_THREADS=1 MPLBACKEND=Agg
unset CROPROW_REQUIRE_VISP CROPROW_REQUIRE_ROS
"$V/bin/python" - > "$LOG/imports.log" 2>&1 <<'PY'
import compileall, importlib, pkgutil, sys
import croprow_ros1
# Training and export need torch (3.11 only); everything else is the runtime.
TRAINING = {'croprow_ros1.segmentation.train', 'croprow_ros1.segmentation.export',
            'croprow_ros1.segmentation.dataset', 'croprow_ros1.segmentation.model',
            'croprow_ros1.segmentation.pseudo'}
ok = compileall.compile_dir(croprow_ros1.__path__[0], quiet=1, force=True, legacy=False)
# The ROS wrappers import rospy and the messages at module level: on a Noetic robot they come
# from /opt/ros; here (no ROS for 3.8) those modules are compiled (above), not imported.
ROS = ('rospy', 'rosgraph', 'genpy', 'sensor_msgs', 'std_msgs', 'std_srvs', 'geometry_msgs',
       'croprow_ros1.msg', 'dynamic_reconfigure', 'diagnostic_updater', 'diagnostic_msgs',
       'tf2_ros', 'visualization_msgs')
bad = []
for m in pkgutil.walk_packages(croprow_ros1.__path__, 'croprow_ros1.'):
    if m.name in TRAINING or m.name.startswith('croprow_ros1.msg'):
        continue
    try:
        importlib.import_module(m.name)
        print('ok', m.name)
    except ModuleNotFoundError as exc:
        if m.name.startswith('croprow_ros1.nodes.') and (exc.name or '').startswith(ROS):
            print('ROS-only (compiled, not imported):', m.name, f'({exc.name})')
        else:
            bad.append(f'{m.name}: {type(exc).__name__}: {exc}')
    except Exception as exc:
        bad.append(f'{m.name}: {type(exc).__name__}: {exc}')
print('\n'.join(bad))
assert 'torch' not in sys.modules, 'a runtime module imported torch'
sys.exit(0 if ok and not bad else 1)
PY
rc=$?; [ "$rc" -ne 0 ] && tail -n 10 "$LOG/imports.log"
result py38_runtime_modules_import "$rc"

# test/unit/nodes tests the ROS wrappers (rospy + messages at import): not without ROS.
"$V/bin/python" -m pytest test/unit -q -p no:cacheprovider --ignore=test/unit/nodes \
  > "$LOG/pytest.log" 2>&1
rc=$?; tail -n 3 "$LOG/pytest.log"
result py38_unit_tests "$rc"

rc=0
"$V/bin/python" -m croprow_ros1.cli detect --images test/fixtures/crdld/image --threads 1 \
  --out "$LOG/detect_py38.csv" > "$LOG/detect.log" 2>&1 || rc=1
"$REPO/.venv/bin/python" -m croprow_ros1.cli detect --images test/fixtures/crdld/image --threads 1 \
  --out "$LOG/detect_py311.csv" >> "$LOG/detect.log" 2>&1 || rc=1
cat "$LOG/detect.log"
[ "$rc" -eq 0 ] && "$V/bin/python" - "$LOG/detect_py38.csv" "$LOG/detect_py311.csv" <<'PY' || rc=1
import csv, sys
a, b = ([r for r in csv.DictReader(open(p))] for p in sys.argv[1:3])
assert [r['image'] for r in a] == [r['image'] for r in b] and len(a) == 8
assert sum(int(r['valid']) for r in a) >= 6, 'fewer than 6 of 8 rows under 3.8'
for x, y in zip(a, b):
    assert x['valid'] == y['valid'], (x, y)
    if x['valid'] == '1':
        assert abs(float(x['heading_error_deg']) - float(y['heading_error_deg'])) < 1.0, (x, y)
        assert abs(float(x['bottom_x']) - float(y['bottom_x'])) < 4.0, (x, y)
print('croprow detect: Python 3.8 and 3.11 agree on', len(a), 'images')
PY
result py38_croprow_detect "$rc"
[ "$fails" -eq 0 ]
