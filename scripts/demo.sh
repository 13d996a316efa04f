#!/usr/bin/env bash
# The expcap demo: runs on data the project generates itself (no downloads, no shared data).
#   bash scripts/demo.sh BIN OUTDIR      (make demo: bash scripts/demo.sh build/cli/expcap out/demo)
# Each step is numbered; later steps (tracking, normalisation, the expression library, retargeting)
# consume the files of the earlier ones. Keep the whole demo under a minute.
set -euo pipefail

if [[ $# -ne 2 ]]; then
  echo "usage: bash scripts/demo.sh BIN OUTDIR" >&2
  exit 2
fi
BIN=$1
OUT=$2
if [[ ! -x "$BIN" ]]; then
  echo "demo: expcap program '$BIN' not found or not executable (build it first: make build)" >&2
  exit 1
fi
mkdir -p "$OUT"
START=$(date +%s)
step() { echo; echo "== Step $1: $2"; }

# --- Step 1: synthetic videos with exact ground truth ------------------------------------------
# 3 people x the paper's four expressions + neutral, 640x480, 3 s at 25 fps, with head motion,
# lighting drift and sensor noise. Each clip: <name>.mp4, <name>.truth.csv, <name>.truth.json;
# OUTDIR/synth/manifest.json lists them (person, expression, files, apex frame).
SYNTH="$OUT/synth"
step 1 "synthesise sample videos -> $SYNTH"
"$BIN" synth -o "$SYNTH" --people 3 --expressions happiness,anger,fear,surprise,neutral \
  --width 640 --height 480 --frames 75 --fps 25 --head-motion 1 --noise 2 --seed 1

# --- Step 2: what the capture library sees in one of them --------------------------------------
step 2 "probe one clip"
"$BIN" probe --count "$SYNTH/p00_happiness.mp4"

# (Further steps are added here: tracking the clips against their truth, normalising, averaging
# into an expression library, retargeting.)

echo
echo "== Demo finished in $(( $(date +%s) - START )) s. Results:"
echo "   videos and ground truth: $SYNTH/ (manifest: $SYNTH/manifest.json)"
echo "   e.g. $SYNTH/p00_surprise.mp4 with truth $SYNTH/p00_surprise.truth.csv"
