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
# A clip whose face is a photograph's (--photo): here one clip's first frame stands in for the
# photo, its truth for the points; with a photo of your own (points from a file or dlib's
# detection) the same command makes clips of a real face with exact truth.
"$BIN" -q synth -o "$SYNTH/photo" --photo "$SYNTH/p01_neutral.mp4" \
  --photo-points "$SYNTH/p01_neutral.truth.csv" --expressions happiness --frames 50 \
  --blink-every 1 --talk 0.1 --seed 2

# --- Step 2: what the capture library sees in one of them --------------------------------------
step 2 "probe one clip"
"$BIN" probe --count "$SYNTH/p00_happiness.mp4"

# --- Step 3: track every clip (paper 6.1) and score it against its ground truth ---------------
# Started from the true first-frame points (--init FILE), as in the paper; they are skin points
# (the generator moves the texture under each point with it: --given-points skin; a person's
# clicks on a real face are features, the default). Error = mean point
# distance over the inter-ocular distance (outer eye corners). One clip also from --init auto
# (dlib), with an overlay video and an error plot to look at.
TRACK="$OUT/track"
mkdir -p "$TRACK"
step 3 "track the clips -> $TRACK"
printf '   %-16s %10s %10s %10s\n' clip "mean err" "p95 err" "worst"
for video in "$SYNTH"/p*_*.mp4; do
  name=$(basename "$video" .mp4)
  "$BIN" -q track "$video" --init "$SYNTH/$name.truth.csv" --given-points skin -o "$TRACK/$name.json" \
    --csv "$TRACK/$name.csv"
  "$BIN" compare "$TRACK/$name.csv" "$SYNTH/$name.truth.csv" > "$TRACK/$name.compare.txt"
  mean=$(sed -n 's/^mean error *//p' "$TRACK/$name.compare.txt")
  p95=$(sed -n 's/^95th percentile *//p' "$TRACK/$name.compare.txt")
  worst=$(sed -n 's/^worst frame *frame [0-9]*, //p' "$TRACK/$name.compare.txt")
  printf '   %-16s %10s %10s %10s\n' "$name" "$mean" "$p95" "$worst"
done
"$BIN" -q track "$SYNTH/p00_happiness.mp4" --init auto -o "$TRACK/p00_happiness.auto.json" \
  --csv "$TRACK/p00_happiness.auto.csv" --overlay "$TRACK/p00_happiness.overlay.mp4"
"$BIN" compare "$TRACK/p00_happiness.auto.csv" "$SYNTH/p00_happiness.truth.csv" \
  --plot "$TRACK/p00_happiness.auto.error.png" | sed -n 's/^mean error */   --init auto on p00_happiness: mean error /p'
"$BIN" -q track "$SYNTH/photo/p00_happiness.mp4" --init "$SYNTH/photo/p00_happiness.truth.csv" \
  --given-points skin -o "$SYNTH/photo/p00_happiness.track.json" --csv "$SYNTH/photo/p00_happiness.track.csv"
"$BIN" compare "$SYNTH/photo/p00_happiness.track.csv" "$SYNTH/photo/p00_happiness.truth.csv" |
  sed -n 's/^mean error */   the --photo clip (smiling, blinking, talking): mean error /p'

# --- Step 4: normalised motion and its segments (paper 6.2 step 1) ------------------------------
MOTION="$OUT/motion"
mkdir -p "$MOTION"
step 4 "normalise one track, find its expression segment, plot its motion -> $MOTION"
"$BIN" -q normalize "$TRACK/p00_surprise.json" -o "$MOTION/p00_surprise.motion.json"
"$BIN" -q segment "$MOTION/p00_surprise.motion.json" --plot "$MOTION/p00_surprise.segments.png"
"$BIN" -q plot "$MOTION/p00_surprise.motion.json" -o "$MOTION/p00_surprise.motion.png" --parts brow_left,brow_right,mouth

# --- Step 5: the expression library and average expressions (paper 6.2 steps 2-3) ---------------
LIB="$OUT/library"
mkdir -p "$LIB"
DB="$LIB/expressions.sqlite"
rm -f "$DB" "$DB-wal" "$DB-shm"
step 5 "build the expression library from the tracks, average each expression, plot -> $LIB"
for track in "$TRACK"/p*_*.json; do
  name=$(basename "$track" .json)
  case "$name" in *.auto|*_neutral) continue ;; esac
  person=${name%%_*}
  expression=${name#*_}
  "$BIN" -q library add --db "$DB" --expression "$expression" --person "$person" "$track" \
    --video "$SYNTH/$name.mp4" > /dev/null
done
for expression in happiness anger fear surprise; do
  "$BIN" -q library average --db "$DB" --expression "$expression" --frames 40 -o "$LIB/$expression.average.json" \
    | head -1 | sed 's/^/   /'
  "$BIN" -q plot "$LIB/$expression.average.json" -o "$LIB/$expression.average.png" \
    --parts brow_left,eye_left,mouth > /dev/null
done
"$BIN" -q library export --db "$DB" --format json -o "$LIB/expressions.json" | sed 's/^/   /'

# --- Step 6: retarget the averages onto a face that did not contribute (paper 6.3) ---------------
RT="$OUT/retarget"
mkdir -p "$RT"
step 6 "put the average expressions onto another face -> $RT"
"$BIN" -q synth -o "$RT/newcomer" --people 1 --expressions neutral --frames 2 --seed 99 > /dev/null
FACE="$RT/newcomer/p00_neutral.truth.csv"
for expression in happiness surprise; do
  "$BIN" -q retarget --db "$DB" --expression "$expression" --face "$FACE" --gain 1.5 \
    -o "$RT/$expression.csv" --overlay "$RT/$expression.mp4" | sed 's/^/   /'
  "$BIN" -q retarget --db "$DB" --expression "$expression" --face "$FACE" --gain 1.5 \
    -o "$RT/$expression.apex.csv" --overlay "$RT/$expression.apex.png" > /dev/null
done

# --- Step 7: the face says こんにちは, with sound (paper 5, Fig. 6) --------------------------------
SPEAK="$OUT/speak"
mkdir -p "$SPEAK"
# The newcomer is first made a caricature (shipped eigenspace, the caricature command's default
# intensities); its own (exaggerated) mouth gives the six shapes, each held to the constraints.
step 7 "the newcomer's caricature says こんにちは with sound (mouth shapes of its own mouth, timed by espeak-ng) -> $SPEAK"
"$BIN" -q speak "$FACE" --shape 2.5 --arrangement 2 --text "こんにちは" -o "$SPEAK/konnichiwa.mp4" --csv "$SPEAK/konnichiwa.csv" \
  --cues "$SPEAK/konnichiwa.cues.json" --sheet "$SPEAK/mouth_shapes.png" | sed 's/^/   /'

# --- Step 8: caricatures of generated faces (paper 3, Fig. 2 b-e) ---------------------------------
# The eigenspaces of a population of 40 generated people (their neutral faces), then caricatures of
# the demo's people against that population: a contact sheet per face of the input, the mean face,
# the shapes alone exaggerated (Fig. 2 d) and shapes + arrangement (Fig. 2 e) at 2x and 3x; drawings
# (SVG) at the default intensities with the shipped eigenspace (811 real faces) beside them.
CAR="$OUT/caricature"
mkdir -p "$CAR"
step 8 "eigenspace of 40 generated faces, caricatures of the demo's people -> $CAR"
"$BIN" -q synth -o "$CAR/people" --people 40 --expressions neutral --frames 1 --width 320 --height 240 \
  --iod 60 --head-motion 0 --seed 11 > /dev/null
"$BIN" -q eigenspace build "$CAR"/people/p*_neutral.truth.csv -o "$CAR/population_space.json"
"$BIN" -q eigenspace show "$CAR/population_space.json" --picture "$CAR/population_space.png" | sed -n '4,12s/^/   /p'
"$BIN" -q caricature "$SYNTH"/p*_neutral.truth.csv "$FACE" --space "$CAR/population_space.json" \
  -o "$CAR/drawings" --format png --sheet "$CAR/sheet.png" --sheet-intensities 2,3 --csv "$CAR/caricatures.csv"
"$BIN" caricature "$SYNTH"/p*_neutral.truth.csv "$FACE" -o "$CAR/shipped" --csv "$CAR/shipped.csv" 2>&1 | grep -v '% (' | sed 's/^/   /'

# --- Step 9: the averages on caricatures of two generated people (paper 6.2 step 3, 6.3) ---------
# Each person's caricature (the shipped eigenspace) moves with the four average expressions, each
# part's motion scaled to its exaggeration; a contact sheet of frames 1, 8, 14, 21 (the paper's
# figures) beside each video, the hair taken from the person's neutral clip.
ANIM="$OUT/animate"
mkdir -p "$ANIM"
step 9 "animate the average expressions on two people's caricatures -> $ANIM"
"$BIN" -q synth -o "$ANIM/people" --people 2 --expressions neutral --frames 2 --seed 7 > /dev/null
for person in p00 p01; do
  for expression in happiness anger fear surprise; do
    "$BIN" -q animate "$ANIM/people/${person}_neutral.truth.csv" --shape 3 --arrangement 2.5 \
      --db "$DB" --expression "$expression" --extrapolate 0.3 --size 384 \
      --hair "$ANIM/people/${person}_neutral.mp4" \
      -o "$ANIM/${person}_$expression.mp4" --sheet "$ANIM/${person}_$expression.sheet.png" | sed 's/^/   /'
  done
done

# --- Step 10: one recording in, its moving caricature out (the whole chain in one command) -------
step 10 "caricature-video on a generated clip -> $ANIM/p00_happiness.caricature.mp4"
"$BIN" -q caricature-video "$SYNTH/p00_happiness.mp4" --init "$SYNTH/p00_happiness.truth.csv" \
  -o "$ANIM/p00_happiness.caricature.mp4" --csv "$ANIM/p00_happiness.caricature.csv" | sed 's/^/   /'

echo
echo "== Demo finished in $(( $(date +%s) - START )) s. Results:"
echo "   videos and ground truth: $SYNTH/ (manifest: $SYNTH/manifest.json)"
echo "   e.g. $SYNTH/p00_surprise.mp4 with truth $SYNTH/p00_surprise.truth.csv"
echo "   tracks, scores, overlay video and error plot: $TRACK/ (p00_happiness.overlay.mp4, *.error.png)"
echo "   normalised motion, segments and plots: $MOTION/"
echo "   expression library: $DB (export $LIB/expressions.json), average plots $LIB/*.average.png"
echo "   retargeted expressions: $RT/*.mp4 and $RT/*.apex.png"
echo "   caricatures: contact sheet $CAR/sheet.png, eigenspace $CAR/population_space.png, drawings $CAR/shipped/*.svg"
echo "   speech (a caricature): $SPEAK/konnichiwa.mp4 (with sound), cues $SPEAK/konnichiwa.cues.json, shapes $SPEAK/mouth_shapes.png"
echo "   animated caricatures: $ANIM/*.mp4 with contact sheets $ANIM/*.sheet.png"
