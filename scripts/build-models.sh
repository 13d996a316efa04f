#!/usr/bin/env bash
# Regenerates the derived models shipped in models/ from the real annotations in shared/data,
# through the expcap program (so the files are exactly what a user would build):
#   models/shape_model_59.json         the tracker's 59-point shape model (PDM)
#   models/caricature_eigenspace.json  the caricature's default eigenspaces (part shapes + arrangement)
#   models/mouth_population.json       speech's mouth population: the same faces as caricatures of
#                                      that eigenspace at shape x arrangement 1, 1.5, 2, 2.5, 3
#                                      (25 x 811 caricatures: ~1 CPU minute)
# Usage: scripts/build-models.sh [BUILD_DIR]   (EXPCAP_SHARED_DATA overrides ../shared/data)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
bin=${EXPCAP_BIN:-$build/cli/expcap}
data=${EXPCAP_SHARED_DATA:-$root/../shared/data}
faces=$data/shapes/lfpw_train_68pt
[ -x "$bin" ] || { echo "build-models: no expcap program at $bin (build first)" >&2; exit 1; }
[ -d "$faces" ] || { echo "build-models: $faces not found (set EXPCAP_SHARED_DATA)" >&2; exit 1; }
count=$(find "$faces" -maxdepth 1 -name '*.pts' | wc -l)
provenance="$count iBUG 68-point annotations of the LFPW training faces (300-W, lfpw/trainset), mapped to the expcap59 points; iBUG research-only terms; mean and eigenvectors only"
# 7 significant digits: far below annotation noise (1e-7 of a face), keeps each file small.
"$bin" -q shape-model build "$faces" -o "$root/models/shape_model_59.json" --digits 7 \
  --provenance "$provenance"
"$bin" -q eigenspace build "$faces" -o "$root/models/caricature_eigenspace.json" --digits 7 \
  --provenance "$provenance"
# 6 significant digits: the statistics are means over ~800 faces (their standard error ~3e-3).
"$bin" -q eigenspace mouth-population "$faces" --space "$root/models/caricature_eigenspace.json" \
  --shape-grid 1,1.5,2,2.5,3 --arrangement-grid 1,1.5,2,2.5,3 --digits 6 \
  -o "$root/models/mouth_population.json" --provenance "$count LFPW training faces (iBUG 68-point annotations of 300-W mapped to the expcap59 points)"
ls -l "$root/models/shape_model_59.json" "$root/models/caricature_eigenspace.json" "$root/models/mouth_population.json"
