#!/usr/bin/env bash
# The main job: set up (Debian packages, .venv, catkin build; runtime requirements only, no
# training extras), then run the perception on CRDLD fixture images with the shipped U-Net (CSV +
# overlays, errors against the labels), benchmark it, replay CRDLD v2 frames as a compressed bag
# through the launched ROS pipeline (the robot's view: overlay contact sheet, GIF, timeline plot),
# and run the closed-loop row following and row-exit trials of both control laws. Results in
# demo_out/.
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$REPO"

tools/bootstrap.sh runtime
# shellcheck source=tools/env.sh
source tools/env.sh

mkdir -p demo_out
echo "== U-Net + triangle scan on sugar-beet fixtures (CRDLD v1 val)"
croprow detect --images test/fixtures/crdld/image --out demo_out/detections.csv --overlays demo_out/overlays
echo "== the same on maize frames (CRDLD v2)"
croprow detect --images test/fixtures/maize --out demo_out/maize.csv --overlays demo_out/maize_overlays
echo "== errors against the fixture labels (8 images: eps_fixed and the raw errors per image;"
echo "   eps_paper normalises by the largest error of a whole test set, so it means nothing on 8)"
croprow evaluate --dataset test/fixtures/crdld --out demo_out/evaluation > demo_out/evaluation.json
python - demo_out/evaluation <<'PY'
import csv, json, sys
from pathlib import Path
from croprow_ros1.evaluation.metric import P_MAX_FIXED, THETA_MAX_FIXED
out = Path(sys.argv[1])
s = json.loads((out / "summary.json").read_text())
s = s.get("overall", s)
print(f"  eps_fixed {100 * s['eps_fixed']:.1f} % (fixed bounds {THETA_MAX_FIXED:g} deg / "
      f"{P_MAX_FIXED:g} px), "
      f"median |dtheta| {s['theta_median']:.2f} deg, median |dP| {s['offset_median']:.1f} px, "
      f"{s['n_failures']} failures of {s['n']}")
print("  image    dtheta [deg]  dP [px]")
for r in csv.DictReader((out / "per_image.csv").open()):
    print(f"  {r['image']:8s} {float(r['dtheta']) if r['dtheta'] else float('nan'):11.2f}  "
          f"{float(r['dp']) if r['dp'] else float('nan'):7.1f}")
PY
echo "== speed (2 threads)"
croprow bench --images test/fixtures/crdld/image --n 100 --json demo_out/bench.json
echo "== the robot's view: CRDLD v2 frames as a compressed bag through the launched ROS pipeline"
croprow replay --out demo_out/robot_view
echo "== closed loop: convergence and row exit (ViSP IBVS and the paper's P law)"
croprow simulate | tee demo_out/closed_loop.txt
echo "== closed loop with images: field simulator -> U-Net -> triangle scan -> IBVS -> robot (one row)"
croprow sim-eval servo --trials 1 --seed 0 --scenario scenarios/demo.yaml --frames 200 --quiet \
  --out demo_out/sim_servo | tail -1
echo "demo: sim_servo/ holds summary.json, servo.png and frames/ (camera | mask, detected and true row)"
echo "demo: results in demo_out/: detections.csv, overlays/, maize_overlays/, evaluation/ (per_image.csv),"
echo "  bench.json, closed_loop.txt, robot_view/ (robot_view.png contact sheet, robot_view.gif,"
echo "  timeline.png: heading error, offset, omega and state over time; timeline.csv; field_v2.bag)"
