#!/usr/bin/env bash
# The main job: set up (Debian packages, .venv, catkin build), then detect the central crop row
# in the fixture images with the excess-green baseline; results in demo_out/.
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$REPO"

tools/bootstrap.sh runtime
# shellcheck source=tools/env.sh
source tools/env.sh

mkdir -p demo_out
croprow detect --images test/fixtures/crdld/image --detector exg \
  --out demo_out/detections.csv --overlays demo_out/overlays
echo "demo: wrote demo_out/detections.csv and demo_out/overlays/"
