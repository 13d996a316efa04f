#!/usr/bin/env bash
# Wall time of `expcap batch` over the real clips at --jobs 2 against the sum of the same clips'
# single runs (the same four commands typed one after the other: track --init auto, normalize,
# segment, library add, at their default threads), measured in the same run (issue 11; goal: the
# batch takes at most 0.6 of the sum). Also --jobs 1, to separate the parallel gain from the
# per-item cost. Nothing is committed: everything goes to a temp dir.
#   [BENCH_JOBS="2 1"] [BENCH_BASELINE=OTHER_EXPCAP] bench/batch_bench.sh [BUILD_DIR] [VIDEO_DIR]
# VIDEO_DIR defaults to ../shared/data/videos (the 7 clips of shared/data/README.md).
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$here/build}"
videos="${2:-$here/../shared/data/videos}"
expcap="$build/cli/expcap"
[[ -x "$expcap" ]] || { echo "batch_bench.sh: $expcap not built" >&2; exit 1; }
[[ -d "$videos" ]] || { echo "batch_bench.sh: $videos absent; skipped" >&2; exit 0; }
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

now() { date +%s.%N; }
# CPU seconds (user + sys) of all finished child processes of this shell so far, into $CPU (bash
# `times`, called in this shell: a subshell's children are not this shell's).
cpu() {
  times > "$work/times"
  CPU=$(awk 'NR == 2 {t = 0; for (i = 1; i <= 2; ++i) {split($i, a, /[ms]/); t += a[1] * 60 + a[2]}
                      print t}' "$work/times")
}
# "onset:offset" source frames of the segment with the largest peak in `expcap segment --json`.
strongest_segment() {
  awk -F': ' '/"onset_frame"/ {on=$2+0} /"offset_frame"/ {off=$2+0}
              /"peak_magnitude"/ {p=$2+0; if (p > best) {best=p; seg=on ":" off}}
              END {print seg}' "$1"
}
echo "video,person,expression" > "$work/manifest.csv"
clips=("$videos"/*.mp4)
for v in "${clips[@]}"; do
  echo "$v,$(basename "$v" .mp4),take" >> "$work/manifest.csv"
done
echo "batch bench: ${#clips[@]} clips from $videos, $(nproc) cores"

# The single runs, one clip after the other.
echo "  load: $(uptime | sed 's/.*load average/load average/')"
sum=0
cpu; c0=$CPU
mkdir -p "$work/single"
for v in "${clips[@]}"; do
  name=$(basename "$v" .mp4)
  s=$(now)
  status=ok
  {
    "$expcap" -q track "$v" --init auto -o "$work/single/$name.json" --csv "$work/single/$name.csv" &&
    "$expcap" -q normalize "$work/single/$name.json" -o "$work/single/$name.motion.json" --interpolate &&
    "$expcap" -q segment "$work/single/$name.motion.json" --json --plot "$work/single/$name.png" \
      > "$work/single/$name.segments.json" &&
    seg=$(strongest_segment "$work/single/$name.segments.json") && [[ -n "$seg" ]] &&
    "$expcap" -q library add --db "$work/single.sqlite" --expression take --person "$name" \
      "$work/single/$name.motion.json" --frames "$seg"
  } > /dev/null 2>&1 || status=failed
  e=$(now)
  t=$(awk -v a="$s" -v b="$e" 'BEGIN {print b - a}')
  sum=$(awk -v a="$sum" -v b="$t" 'BEGIN {print a + b}')
  printf "  single %-14s %7.2f s  %s\n" "$name" "$t" "$status"
done
cpu; sum_cpu=$(awk -v a="$CPU" -v b="$c0" 'BEGIN {print a - b}')
printf "  sum of single runs      %7.2f s  CPU %.2f s\n" "$sum" "$sum_cpu"

# The batch at each --jobs; with BENCH_BASELINE=OTHER_EXPCAP also that program's batch (e.g. a build
# of an earlier commit), for a before/after in the same run.
run_batch() {  # label program jobs
  local s e t c
  s=$(now)
  cpu; c0=$CPU
  "$2" -q batch "$work/manifest.csv" --db "$work/$1$3.sqlite" -o "$work/$1-out$3" \
    --jobs "$3" > "$work/$1$3.txt" 2>&1 || true
  e=$(now)
  t=$(awk -v a="$s" -v b="$e" 'BEGIN {print b - a}')
  cpu; c=$(awk -v a="$CPU" -v b="$c0" 'BEGIN {print a - b}')
  printf "  %-8s batch --jobs %d %7.2f s  CPU %.2f s  (%s)  ratio to the sum: wall %.2f, CPU %.2f\n" \
    "$1" "$3" "$t" "$c" "$(head -1 "$work/$1$3.txt" | sed 's/; summary.*//')" \
    "$(awk -v a="$t" -v b="$sum" 'BEGIN {print a / b}')" "$(awk -v a="$c" -v b="$sum_cpu" 'BEGIN {print a / b}')"
}
for jobs in ${BENCH_JOBS:-2 1}; do
  run_batch this "$expcap" "$jobs"
  if [[ -n "${BENCH_BASELINE:-}" ]]; then run_batch baseline "$BENCH_BASELINE" "$jobs"; fi
done
echo "  load: $(uptime | sed 's/.*load average/load average/')"
