#!/usr/bin/env bash
# All tests: pytest test/unit, the rostests (catkin_make run_tests + catkin_test_results), then the
# runtime-only install-space checks (test/install/install_space_test.sh) and the Python 3.8 runtime
# checks (test/install/py38_check.sh).
# Last line: "N passed, N failed"; exit status non-zero when anything failed.
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$REPO"

tools/bootstrap.sh test
# shellcheck source=tools/env.sh
source tools/env.sh

RESULTS="$REPO/.ws/test_results"
rm -rf "$RESULTS" "$REPO/.ws/build/test_results"
mkdir -p "$RESULTS"
export CROPROW_REQUIRE_VISP=1 CROPROW_REQUIRE_ROS=1 MPLBACKEND=Agg

echo "== pytest test/unit"
set +e
# -rs lists every skip with its reason; with CROPROW_REQUIRE_* set, a skip for a missing module
# is a failure (test/unit/conftest.py)
"$REPO/.venv/bin/python" -P -m pytest test/unit -q -rs -p no:cacheprovider \
  --junitxml="$RESULTS/pytest.xml" "$@"
pytest_rc=$?

echo "== rostest (catkin_make run_tests)"
(cd .ws && catkin_make run_tests -j2) > "$RESULTS/run_tests.log" 2>&1
make_rc=$?
grep -E "\[FATAL\]|^\[ROSTEST\]|^(SUMMARY|RESULT|FAILURE|ERROR)|^ \* |FAILURE!|FAIL:|ERROR:" \
  "$RESULTS/run_tests.log" || true
catkin_test_results "$REPO/.ws/build/test_results" > "$RESULTS/catkin_test_results.txt" 2>&1
ctr_rc=$?
cat "$RESULTS/catkin_test_results.txt"

# Scripted checks print "PASS name" / "FAIL name" lines; each line counts as one test.
script_rc=0
for check in install_space py38; do
  case $check in
    install_space) echo "== runtime-only venv + install space, checkout hidden (test/install/install_space_test.sh)" ;;
    py38) echo "== Python 3.8 runtime: imports, ROS-free unit tests, croprow detect (test/install/py38_check.sh)" ;;
  esac
  script="test/install/${check}_test.sh"; [ "$check" = py38 ] && script=test/install/py38_check.sh
  "$script" > "$RESULTS/$check.txt" 2>&1 || script_rc=1
  grep -E "^(PASS|FAIL) " "$RESULTS/$check.txt" || tail -n 20 "$RESULTS/$check.txt"
done
set -e

read -r py_pass py_fail py_skip < <("$REPO/.venv/bin/python" - "$RESULTS/pytest.xml" <<'PY'
import sys, xml.etree.ElementTree as ET
try:
    root = ET.parse(sys.argv[1]).getroot()
except (OSError, ET.ParseError):
    print(0, 1, 0)  # pytest did not even write its report: count it as one failure
    sys.exit()
suites = [root] if root.tag == 'testsuite' else root.findall('testsuite')
n = {k: sum(int(s.get(k, 0)) for s in suites) for k in ('tests', 'failures', 'errors', 'skipped')}
print(n['tests'] - n['failures'] - n['errors'] - n['skipped'], n['failures'] + n['errors'],
      n['skipped'])
PY
)
read -r ros_pass ros_fail ros_skip < <(
  sed -n 's/^Summary: \([0-9]*\) tests, \([0-9]*\) errors, \([0-9]*\) failures, \([0-9]*\) skipped.*/\1 \2 \3 \4/p' \
    "$RESULTS/catkin_test_results.txt" |
    awk 'END { if (NR == 0) print 0, 1, 0; else print $1-$2-$3-$4, $2+$3, $4 }')

# A build error in run_tests or a missing rostest result is a failure even without a count.
[ "$make_rc" -ne 0 ] && [ "$ros_fail" -eq 0 ] && ros_fail=1
[ "$ctr_rc" -ne 0 ] && [ "$ros_fail" -eq 0 ] && ros_fail=1
[ "$pytest_rc" -ne 0 ] && [ "$py_fail" -eq 0 ] && [ "$pytest_rc" -ne 5 ] && py_fail=1

sh_pass=$(cat "$RESULTS"/install_space.txt "$RESULTS"/py38.txt | grep -c "^PASS " || true)
sh_fail=$(cat "$RESULTS"/install_space.txt "$RESULTS"/py38.txt | grep -c "^FAIL " || true)
[ "$script_rc" -ne 0 ] && [ "$sh_fail" -eq 0 ] && sh_fail=1

passed=$((py_pass + ros_pass + sh_pass))
failed=$((py_fail + ros_fail + sh_fail))
echo "skipped: $py_skip pytest, $ros_skip rostest (neither passed nor failed; reasons above)"
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
