#!/usr/bin/env bash
# Runtime-only install, as a robot gets it (run by run_tests.sh; also by hand after a bootstrap):
#  1. .venv-runtime: /usr/bin/python3 --system-site-packages + requirements.txt only (no torch,
#     no test tools, no .pth to the checkout); the check fails if torch is importable there.
#  2. catkin_make install into .ws/install (build .ws/build_install, devel .ws/devel_install) with
#     -DPYTHON_EXECUTABLE=.venv-runtime/bin/python: the installed nodes' and CLI's shebang.
#  3. In a private mount namespace the checkout is hidden under an empty tmpfs (only .venv-runtime
#     and .ws/install are mounted back), the environment is emptied to a systemd-like PATH, the
#     install space alone is sourced, and
#       - the installed `croprow detect` runs on the fixture images with the default model
#         (found in share/croprow_ros1/models);
#       - roslaunch croprow_ros1 croprow_pipeline.launch (model:="" -> the share directory's
#         model) on a private master gets camera frames (check_install.py): valid crop_row and a
#         cmd_vel with v > 0 must come out, with sensor_msgs/Image and with CompressedImage.
# Prints "PASS <name>" / "FAIL <name>" per check (run_tests.sh counts them); exit 1 on a failure.
set -uo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
RT="$REPO/.venv-runtime"
INSTALL="$REPO/.ws/install"
LOG="$REPO/.ws/test_results/install_space"
mkdir -p "$LOG"
fails=0
result() {  # name rc
  if [ "$2" -eq 0 ]; then echo "PASS $1"; else echo "FAIL $1 (logs: $LOG)"; fails=$((fails + 1)); fi
}

# ---- 1. runtime-only venv -----------------------------------------------------------------
rc=0
if [ ! -x "$RT/bin/python" ]; then
  /usr/bin/python3 -m venv --system-site-packages "$RT" > "$LOG/venv.log" 2>&1 || rc=1
fi
stamp="$RT/.stamp-requirements.txt.sha256"
if [ "$rc" -eq 0 ] && [ "$(sha256sum "$REPO/requirements.txt" | cut -d' ' -f1)" != "$(cat "$stamp" 2>/dev/null || true)" ]; then
  "$RT/bin/python" -m pip install --disable-pip-version-check -q -r "$REPO/requirements.txt" \
    >> "$LOG/venv.log" 2>&1 && sha256sum "$REPO/requirements.txt" | cut -d' ' -f1 > "$stamp" || rc=1
fi
if [ "$rc" -eq 0 ] && "$RT/bin/python" -c 'import torch' > /dev/null 2>&1; then
  echo "torch is importable in $RT: the runtime-only check would prove nothing" >> "$LOG/venv.log"
  rc=1
fi
result runtime_venv_without_torch "$rc"
[ "$rc" -eq 0 ] || { tail -n 20 "$LOG/venv.log"; exit 1; }

# ---- 2. install space -----------------------------------------------------------------------
rc=0
(
  export PATH="/usr/bin:/bin:/usr/sbin:/sbin"
  cd "$REPO/.ws" && catkin_make --build build_install -j2 \
    -DCATKIN_DEVEL_PREFIX="$REPO/.ws/devel_install" -DCMAKE_INSTALL_PREFIX="$INSTALL" \
    -DPYTHON_EXECUTABLE="$RT/bin/python" -DCATKIN_ENABLE_TESTING=OFF -DCMAKE_BUILD_TYPE=Release \
    install
) > "$LOG/catkin_make_install.log" 2>&1 || rc=1
result catkin_make_install "$rc"
[ "$rc" -eq 0 ] || { tail -n 40 "$LOG/catkin_make_install.log"; exit 1; }

# ---- 3. run it with the checkout out of reach ---------------------------------------------
STAGE="$(mktemp -d /tmp/croprow_install_test.XXXXXX)"
trap 'rm -rf "$STAGE"' EXIT
mkdir -p "$STAGE/fixtures" "$STAGE/venv" "$STAGE/install" "$STAGE/ros_home"
cp "$REPO"/test/fixtures/crdld/image/*.jpg "$STAGE/fixtures/"
cp "$REPO/test/install/check_install.py" "$STAGE/"
PORT=$((20000 + RANDOM % 20000))
MODES="image compressed"
cat > "$STAGE/inside.sh" <<INSIDE
set -uo pipefail
export HOME=/tmp ROS_HOME="$STAGE/ros_home" ROS_LOG_DIR="$STAGE/ros_home/log"
export ROS_MASTER_URI=http://localhost:$PORT
set +u; source "$INSTALL/setup.bash"; set -u
ok() { if [ "\$2" -eq 0 ]; then echo "PASS \$1"; else echo "FAIL \$1"; fi; }
[ ! -e "$REPO/croprow_ros1" ] && [ ! -e "$REPO/.venv" ] && [ ! -e "$REPO/.ws/devel" ]
ok source_tree_hidden \$?
head -n 1 "$INSTALL/lib/croprow_ros1/segmentation_node" | grep -qx "#!$RT/bin/python"
ok installed_shebang_is_runtime_python \$?
out=\$(croprow detect --images "$STAGE/fixtures" --out "$STAGE/detect.csv" 2>&1); rc=\$?
echo "\$out" | tail -n 3
[ \$rc -eq 0 ] && echo "\$out" | grep -Eq '^8 images, [6-8] with a row'
ok installed_croprow_detect \$?
for mode in $MODES; do
  extra=""; [ \$mode = compressed ] && extra="image:=/camera/color/image_raw/compressed"
  roslaunch -p $PORT croprow_ros1 croprow_pipeline.launch model:="" threads:=1 \$extra \
    > "$LOG/roslaunch_\$mode.log" 2>&1 &
  launch=\$!
  flag=""; [ \$mode = compressed ] && flag=--compressed
  "$RT/bin/python" "$STAGE/check_install.py" --images "$STAGE/fixtures" \$flag > "$LOG/check_\$mode.log" 2>&1
  rc=\$?
  cat "$LOG/check_\$mode.log" | tail -n 2
  kill -INT \$launch; wait \$launch
  grep -q "share/croprow_ros1/models/unet16/model_int8.onnx" "$LOG/roslaunch_\$mode.log" || rc=1
  ok installed_pipeline_\$mode \$rc
done
INSIDE
# Bind the two directories aside, hide the checkout, bind them back, then run with env -i.
unshare -m --propagation private bash -c "
  set -e
  mount --bind '$RT' '$STAGE/venv'
  mount --bind '$INSTALL' '$STAGE/install'
  mount -t tmpfs tmpfs '$REPO'
  mkdir -p '$RT' '$INSTALL' '$LOG'
  mount --bind '$STAGE/venv' '$RT'
  mount --bind '$STAGE/install' '$INSTALL'
  mount --bind '$STAGE' '$LOG'
  exec env -i PATH=/usr/bin:/bin:/usr/sbin:/sbin bash '$STAGE/inside.sh'
" > "$STAGE/inside.out" 2>&1
cat "$STAGE/inside.out"
cp "$STAGE"/*.log "$LOG/" 2>/dev/null || true
n_fail=$(grep -c '^FAIL ' "$STAGE/inside.out" || true)
n_pass=$(grep -c '^PASS ' "$STAGE/inside.out" || true)
expected=$((3 + $(wc -w <<<"$MODES")))
[ $((n_pass + n_fail)) -ge "$expected" ] || { echo "FAIL install_space_run (only $((n_pass + n_fail)) of $expected checks ran)"; fails=$((fails + 1)); }
fails=$((fails + n_fail))
[ "$fails" -eq 0 ]
