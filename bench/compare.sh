#!/usr/bin/env bash
# One run, the same frames, every tracker (issue 7): expcap defaults, dlib detector + predictor on
# every frame, dlib detector every 10th frame + predictor, OpenCV pyramidal LK from dlib's first
# frame; per clip the CPU time (user + sys, /usr/bin/time) of the whole run and of decoding alone
# (`ffmpeg -threads 1 -f null`, the issue's floor; and `expcap probe --count`), and the accuracy:
#  - the annotated dev slice (../shared/data/annotated): the README's rule (bench/score_annotated.py);
#  - the real clips (../shared/data/videos): against dlib on every frame (bench/vs_reference.py:
#    mean, p95, max, > 10 %, jitter of the stable points on still stretches);
#  - generated clips with head turns, blinks, talking and motion blur, against their exact truth
#    (bench/score_generated.py: expcap compare, and the issue's counts), from the true first
#    frame (told it is skin, --given-points skin, as it is; and as features, the default for
#    given points) and from --init auto;
#  - the same from photographs (synth --photo: the real clips' first frames), with and without
#    the head turns;
#  - per clip, the frames with a part contour crossing itself or another part (expcap: found,
#    repaired, written as failed; dlib: found), from the track command's summary.
# Both wall time and CPU time (user + sys) of each run over decoding alone: the issue's goal is
# wall time (the tracker decodes ahead and fits on the second core, so its wall time is below
# its CPU time), while the ratio of CPU times is what stays put on a shared machine (2 cores,
# other builds); the load (uptime) is printed with each clip. Nothing is committed; everything
# goes to a temporary folder.
#   bench/compare.sh [BUILD_DIR] [OUT_DIR]
# EXPCAP_COMPARE_PARTS (default "annotated videos generated photos") picks the parts to run;
# EXPCAP_COMPARE_ROUNDS (default 3) how many interleaved rounds of decoding alone and expcap are
# timed on each clip (the medians are printed, with the range: one run of 0.2 s is noise).
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$here/build}"
out="${2:-$(mktemp -d)}"
mkdir -p "$out"
expcap="$build/cli/expcap"
lk="$build/bench/lk_track"
data="${EXPCAP_SHARED_DATA:-$here/../shared/data}"
parts=" ${EXPCAP_COMPARE_PARTS:-annotated videos generated photos} "
rounds="${EXPCAP_COMPARE_ROUNDS:-3}"
[[ "$rounds" =~ ^[1-9][0-9]*$ ]] || { echo "compare.sh: EXPCAP_COMPARE_ROUNDS must be a positive integer" >&2; exit 1; }
for b in "$expcap" "$lk"; do [[ -x "$b" ]] || { echo "compare.sh: $b not built" >&2; exit 1; }; done

# cpu CMD...: runs CMD, prints its user+sys CPU seconds; its wall seconds go to $out/wall.txt.
cpu() {
  /usr/bin/time -f "%U %S %e" -o "$out/time.txt" "$@" >/dev/null 2>"$out/stderr.txt" ||
    { echo "failed: $*" >&2; tail -3 "$out/stderr.txt" >&2; return 1; }
  awk '{printf "%.3f", $1 + $2}' "$out/time.txt"
  awk '{printf "%.3f", $3}' "$out/time.txt" >"$out/wall.txt"
}

# median V...: the median of the numbers given (the mean of the middle two of an even count).
median() { printf "%s\n" "$@" | sort -g | awk '{v[NR] = $1} END {m = int((NR + 1) / 2); printf "%.3f", NR % 2 ? v[m] : (v[m] + v[m + 1]) / 2}'; }
# range V...: "min-max" of the numbers given.
range() { printf "%s\n" "$@" | sort -g | awk 'NR == 1 {lo = $1} {hi = $1} END {printf "%.2f-%.2f", lo, hi}'; }

# run_all NAME VIDEO: decode floors and the four trackers on VIDEO; CSVs in $out/NAME.*.csv.
run_all() {
  local name="$1" video="$2"
  local frames dec probe t_def t_d1 t_d10 t_lk
  frames=$("$expcap" -q probe --count --json "$video" | awk -F': ' '/decoded_frames/ {gsub(",","",$2); print $2}')
  local w_dec w_def w_d10 r
  local -a c_decs w_decs c_defs w_defs
  probe=$(cpu "$expcap" -q probe --count "$video")
  # Decoding alone and expcap, interleaved, so both see the same load; the last round's track
  # is the one scored.
  for ((r = 0; r < rounds; ++r)); do
    c_decs+=("$(cpu ffmpeg -v error -threads 1 -i "$video" -f null -)")
    w_decs+=("$(cat "$out/wall.txt")")
    c_defs+=("$(cpu "$expcap" track "$video" --init auto -o "$out/$name.expcap.json" --csv "$out/$name.expcap.csv")")
    w_defs+=("$(cat "$out/wall.txt")")
  done
  dec=$(median "${c_decs[@]}")
  w_dec=$(median "${w_decs[@]}")
  t_def=$(median "${c_defs[@]}")
  w_def=$(median "${w_defs[@]}")
  local stats cross cross_d1
  stats=$(grep -o "[0-9]* refits" "$out/stderr.txt" | head -1)
  cross=$(grep -o "contour crossings on .*" "$out/stderr.txt" | head -1)
  t_d1=$(cpu "$expcap" track "$video" --tracker dlib --dlib-detect-every 1 -o "$out/$name.dlib1.json" --csv "$out/$name.dlib1.csv")
  cross_d1=$(grep -o "contour crossings on [0-9]* frames" "$out/stderr.txt" | head -1)
  t_d10=$(cpu "$expcap" -q track "$video" --tracker dlib --dlib-detect-every 10 -o "$out/$name.dlib10.json" --csv "$out/$name.dlib10.csv")
  w_d10=$(cat "$out/wall.txt")
  t_lk=$(cpu "$lk" "$video" "$out/$name.lk.csv")
  echo "$name: $frames frames; CPU s (x decode, ms/frame; decode and expcap medians of $rounds rounds): decode $dec, probe $probe;" \
    "expcap $t_def ($(awk -v a="$t_def" -v b="$dec" -v n="$frames" 'BEGIN {printf "%.1fx, %.2f", a/b, 1000*a/n}'); $stats)," \
    "dlib every frame $t_d1 ($(awk -v a="$t_d1" -v b="$dec" -v n="$frames" 'BEGIN {printf "%.1fx, %.2f", a/b, 1000*a/n}'))," \
    "dlib detect/10 $t_d10 ($(awk -v a="$t_d10" -v b="$dec" -v n="$frames" 'BEGIN {printf "%.1fx, %.2f", a/b, 1000*a/n}'))," \
    "LK $t_lk ($(awk -v a="$t_lk" -v b="$dec" -v n="$frames" 'BEGIN {printf "%.1fx, %.2f", a/b, 1000*a/n}'))"
  echo "$name: wall s (x decode's wall; medians of $rounds interleaved rounds, range): decode $w_dec ($(range "${w_decs[@]}")), expcap $w_def ($(range "${w_defs[@]}"))" \
    "($(awk -v a="$w_def" -v b="$w_dec" 'BEGIN {printf "%.1fx", a/b}'))," \
    "dlib detect/10 $w_d10 ($(awk -v a="$w_d10" -v b="$w_dec" 'BEGIN {printf "%.1fx", a/b}'));" \
    "load $(cut -d' ' -f1 /proc/loadavg)"
  echo "$name: expcap $cross; dlib every frame $cross_d1"
}

echo "== bench/compare.sh $(date -u +%FT%TZ), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg), $(git -C "$here" rev-parse --short HEAD)"
ann="$data/annotated"
if [[ "$parts" == *" annotated "* && -f "$ann/talking_dev.webm" ]]; then
  echo "-- annotated dev slice (1000 frames), error vs the annotation (README rule)"
  run_all annotated "$ann/talking_dev.webm"
  for m in expcap dlib1 dlib10 lk; do
    python3 "$here/bench/score_annotated.py" "$out/annotated.$m.csv" "$ann/talking_dev.truth.csv"
  done
fi
if [[ "$parts" == *" videos "* && -d "$data/videos" ]]; then
  echo "-- real clips, vs dlib detector + predictor on every frame"
  for v in "$data"/videos/*.mp4; do
    n=$(basename "$v" .mp4)
    run_all "$n" "$v"
    for m in expcap dlib10 lk; do
      python3 "$here/bench/vs_reference.py" "$out/$n.$m.csv" "$out/$n.dlib1.csv"
    done
  done
fi

# track_generated DIR PREFIX: every clip of DIR (expcap synth's output) tracked from its true
# first frame as skin points (given) and as features (givenf), from --init auto, and by dlib per
# frame, to PREFIX<clip>.<mode>.json; then scored against the truth (bench/score_generated.py).
track_generated() {
  local dir=$1 prefix=$2 v n truth
  for v in "$dir"/*.mp4; do
    n=$(basename "$v" .mp4)
    truth="$dir/$n.truth.csv"
    "$expcap" -q track "$v" --init "$truth" --given-points skin -o "$prefix$n.given.json"
    "$expcap" -q track "$v" --init "$truth" -o "$prefix$n.givenf.json"
    "$expcap" -q track "$v" --init auto -o "$prefix$n.auto.json"
    "$expcap" -q track "$v" --tracker dlib --dlib-detect-every 1 -o "$prefix$n.dlib1.json"
  done
  python3 "$here/bench/score_generated.py" "$expcap" "$dir" "$prefix"
}

if [[ "$parts" == *" generated "* ]]; then
  echo "-- generated clips (head turns 20 deg out of plane, in-plane motion, blinks, talking, motion blur), vs truth"
  "$expcap" -q synth -o "$out/gen" --people 3 --expressions happiness,surprise --width 640 --height 480 \
    --frames 150 --iod 100 --yaw 20 --blink-every 2 --talk 0.15 --motion-blur 0.5 >/dev/null
  track_generated "$out/gen" "$out/"
fi
if [[ "$parts" == *" photos "* ]]; then
  # The generated clips' faces are drawn, and dlib reads them 3.8-5.5 % IOD off (real faces: ~1.3 %).
  # These clips are made from photographs instead (synth --photo): the first frame of every real
  # clip and of the annotated slice, with dlib's points there as the truth of the first frame.
  # The truth after it is exact: the photographed skin under each point moves with the point.
  echo "-- generated clips of photographed faces (first frames of the real clips, dlib's points), vs truth"
  photos=()
  for v in "$data"/videos/*.mp4 "$data"/annotated/talking_dev.webm; do
    [[ -f "$v" ]] && photos+=(--photo "$v")  # a video's first frame, dlib's points on it
  done
  for set in "blinks --blink-every 2 --talk 0.15" "turns --yaw 20 --blink-every 2 --talk 0.15"; do
    name=${set%% *}
    # shellcheck disable=SC2086
    "$expcap" -q synth -o "$out/photo_$name" "${photos[@]}" --expressions happiness,surprise \
      --width 640 --height 480 --frames 150 --iod 100 --motion-blur 0.5 ${set#* } >/dev/null
    echo "   set: $name (${set#* })"
    track_generated "$out/photo_$name" "$out/ph_$name."
  done
fi
echo "outputs in $out"
