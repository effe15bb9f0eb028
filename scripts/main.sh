#!/usr/bin/env bash
# The main job. Until the end-to-end demo exists: the attitude filter on the bundled BROAD trial
# (magnet attached 5 cm from the IMU), its orientation written as CSV, and its accuracy against
# the optical reference with BROAD's metric, as a table and a picture.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out}
mkdir -p "$OUT"
TRIAL=tests/data/broad/36_disturbed_attached_magnet_5cm
echo "== mocap-filter on ${TRIAL}.csv.gz -> $OUT/trial36_orientation.csv"
build/bin/mocap-filter -i "${TRIAL}.csv.gz" -o "$OUT/trial36_orientation.csv" --frame ENU
echo "== accuracy against the optical reference (mocap-filter-eval)"
build/bin/mocap-filter-eval --data tests/data/broad --png "$OUT/trial36_error.png" --json "$OUT/trial36_error.json"
echo "== wrote $OUT/trial36_orientation.csv, $OUT/trial36_error.png, $OUT/trial36_error.json"
