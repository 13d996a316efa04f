#!/usr/bin/env bash
# Robustness of the eigenspace caricature over the 811 real annotated LFPW shapes (issue 8): at 1x,
# 2x, 3x and the defaults, how many faces are broken (constraint violations, caricature/constraints.h)
# for the classic uniform exaggeration away from the mean face, for the eigenspace merge before
# the adjustment and after it; the variance explained per space; pictures of the worst cases.
# Usage: scripts/eval_caricature.sh [BUILD_DIR] [OUT_DIR]   (EXPCAP_SHARED_DATA overrides ../shared/data)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
out=${2:-$root/out/eval_caricature}
data=${EXPCAP_SHARED_DATA:-$root/../shared/data}
faces=$data/shapes/lfpw_train_68pt
eval_bin=$build/bench/caricature_eval
[ -x "$eval_bin" ] || { echo "eval_caricature: $eval_bin missing (build the bench target caricature_eval)" >&2; exit 1; }
[ -d "$faces" ] || { echo "eval_caricature: $faces not found (set EXPCAP_SHARED_DATA)" >&2; exit 1; }
mkdir -p "$out"
# The shipped eigenspace is built from these same faces; evaluate with it.
"$eval_bin" "$faces" "$out" --space "$root/models/caricature_eigenspace.json"
echo "eval_caricature: $out/summary.md, $out/summary.json, worst cases $out/worst_*.png"
