#!/usr/bin/env bash
# The main job: set up (Debian packages, .venv, catkin build), then run the perception on CRDLD
# fixture images with the shipped U-Net (CSV + overlays), benchmark it, and run the closed-loop
# row following and row-exit trials of both control laws. Results in demo_out/.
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
echo "== epsilon score against the fixture labels"
croprow evaluate --dataset test/fixtures/crdld --out demo_out/evaluation > demo_out/evaluation.json
grep -E '"(eps_paper|eps_fixed|failures)"' demo_out/evaluation.json
echo "== speed (2 threads)"
croprow bench --images test/fixtures/crdld/image --n 100 --json demo_out/bench.json
echo "== closed loop: convergence and row exit (ViSP IBVS and the paper's P law)"
croprow simulate | tee demo_out/closed_loop.txt
echo "== closed loop with images: field simulator -> U-Net -> triangle scan -> IBVS -> robot (one row)"
croprow sim-eval servo --trials 1 --seed 0 --scenario scenarios/demo.yaml --frames 200 --quiet \
  --out demo_out/sim_servo | tail -1
echo "demo: sim_servo/ holds summary.json, servo.png and frames/ (camera | mask, detected and true row)"
echo "demo: results in demo_out/ (detections.csv, overlays/, maize_overlays/, evaluation/report.md, bench.json, closed_loop.txt)"
