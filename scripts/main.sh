#!/usr/bin/env bash
# The main job: the end-to-end demo on simulated wearers (mocap-demo: three wearers walking and
# running, 15 sensor daemons each, simulated DGPS, fusion, over multicast in a private network
# namespace, recorded, scored against the ground truth, rendered to MP4/PNG), then the attitude filter on the bundled real BROAD trial (magnet attached 5 cm
# from the IMU) scored against the optical reference with BROAD's metric, as a table and a picture.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out}
mkdir -p "$OUT"
if ! build/bin/mocap-demo --wearers 3 --duration 20 --out "$OUT"; then
  echo "== the demo failed or could not make a private network namespace (root): see above" >&2
fi
build/bin/mocap-export -i "$OUT/demo.lcmlog" --csv "$OUT/demo_postures.csv" --bvh "$OUT/demo_ann.bvh" --wearer ann
TRIAL=tests/data/broad/36_disturbed_attached_magnet_5cm
echo "== mocap-filter on ${TRIAL}.csv.gz -> $OUT/trial36_orientation.csv"
build/bin/mocap-filter -i "${TRIAL}.csv.gz" -o "$OUT/trial36_orientation.csv" --frame ENU
echo "== accuracy against the optical reference (mocap-filter-eval)"
build/bin/mocap-filter-eval --data tests/data/broad --png "$OUT/trial36_error.png" --json "$OUT/trial36_error.json"
echo "== wrote $OUT/trial36_orientation.csv, $OUT/trial36_error.png, $OUT/trial36_error.json"
