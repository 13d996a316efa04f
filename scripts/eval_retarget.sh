#!/usr/bin/env bash
# Retargeting check on real faces (paper 6.2: average expressions exist to be put onto other
# people). Leave-one-out over the people of shared/data/videos who smile: the average smile of
# the others, put onto the held-out person's neutral face with `expcap retarget`, is compared
# with that person's real smile (NME, fraction of the reference's outer-eye-corner distance),
# against the baseline of the neutral face itself.
#
# Shapes come from dlib (`expcap landmarks`) on two frames per clip, a neutral and a smile,
# chosen by eye from the clips (table below) and entered into the library as two-frame tracks.
#
# Usage: scripts/eval_retarget.sh [BUILD_DIR] [OUT_DIR]
#   BUILD_DIR: where cli/expcap is (default build); OUT_DIR: results (default out/eval_retarget).
#   EXPCAP_SHARED_DATA: the shared data folder (default ../shared/data beside the checkout).
# Output: one line per held-out person and the means, on stdout and in OUT_DIR/results.txt;
# OUT_DIR/<person>.overlay.png draws the retargeted smile (red) on the neutral (grey).
set -euo pipefail

here="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$here/build}"
out="${2:-$here/out/eval_retarget}"
data="${EXPCAP_SHARED_DATA:-$here/../shared/data}"
expcap="${EXPCAP:-$build/cli/expcap}"  # EXPCAP: the program, overriding BUILD_DIR
[ -x "$expcap" ] || { echo "eval_retarget: $expcap not built (make build)" >&2; exit 1; }
[ -d "$data/videos" ] || { echo "eval_retarget: $data/videos absent (set EXPCAP_SHARED_DATA)" >&2; exit 1; }
command -v ffmpeg >/dev/null || { echo "eval_retarget: ffmpeg missing" >&2; exit 1; }

# person clip neutral_frame smile_frame (source frame indices). lp_d14 starts smiling, so its
# neutral is later; lp_d3 "smiles" into a grimace with a wink (kept: a hard case, and the report
# gives the figure without it too). lp_d6 and cap12/cap13 never really smile.
people=(
  "lp_d0 lp_d0.mp4 0 51"
  "lp_d9 lp_d9.mp4 0 306"
  "lp_d14 lp_d14.mp4 333 3"
  "lp_d3 lp_d3.mp4 0 15"
)

# EVAL_PEOPLE="lp_d0 lp_d9 lp_d14" restricts the evaluation to those people.
if [ -n "${EVAL_PEOPLE:-}" ]; then
  kept=()
  for row in "${people[@]}"; do
    for want in $EVAL_PEOPLE; do [ "${row%% *}" = "$want" ] && kept+=("$row"); done
  done
  people=("${kept[@]}")
fi
[ "${#people[@]}" -ge 2 ] || { echo "eval_retarget: need at least two people" >&2; exit 1; }

mkdir -p "$out/frames"
# `expcap landmarks` CSV (image,success,x..,y..) rows -> track CSV rows numbered from 0.
to_track() {
  awk -F, 'NR == 1 { printf "frame,timestamp,confidence,success"; for (i = 3; i <= NF; i++) printf ",%s", $i; print ""; next }
           { printf "%d,%.6f,1,%s", NR - 2, (NR - 2) * 0.04, $2; for (i = 3; i <= NF; i++) printf ",%s", $i; print "" }'
}

for row in "${people[@]}"; do
  read -r name clip neutral smile <<<"$row"
  for which in neutral smile; do
    n=${!which}
    ffmpeg -loglevel error -y -i "$data/videos/$clip" -vf "select=eq(n\,$n)" -vsync vfr -frames:v 1 \
      "$out/frames/$name.$which.png"
  done
  "$expcap" -q landmarks --csv "$out/$name.landmarks.csv" "$out/frames/$name.neutral.png" \
    "$out/frames/$name.smile.png" >/dev/null
  if awk -F, 'NR > 1 && $2 != 1 { bad = 1 } END { exit !bad }' "$out/$name.landmarks.csv"; then
    echo "eval_retarget: dlib found no face in a frame of $clip" >&2; exit 1
  fi
  to_track <"$out/$name.landmarks.csv" >"$out/$name.track.csv"      # neutral, smile
  head -2 "$out/$name.track.csv" >"$out/$name.neutral.csv"
  { head -1 "$out/$name.track.csv"; sed -n 3p "$out/$name.track.csv" | sed 's/^1,[^,]*,/0,0.000000,/'; } \
    >"$out/$name.smile.csv"
done

# NME of the shape in row 2 of track CSV $1 against row 2 of $2 (the reference): mean point
# distance / the reference's IOD (points 35-44). $3 = "image": as the pixels are (what
# `expcap compare` reports); "pose": each shape first mapped into its own canonical frame (paper
# 6.2 step 1 triangle 35, 44, 32), so that the head turning between the neutral and the smile
# frame of the real clip does not count as expression error. $4 = "all" or "mouth" (47-58).
nme() {
  awk -F, -v mode="$3" -v part="$4" '
    BEGIN { f = 0 }
    FNR == 2 { for (i = 0; i < 59; i++) { x[f, i] = $(5 + i); y[f, i] = $(64 + i) } f++ }
    END {
      for (s = 0; s < 2; s++) {
        if (mode == "pose") {
          cx = (x[s,35] + x[s,44] + x[s,32]) / 3; cy = (y[s,35] + y[s,44] + y[s,32]) / 3
          ux = x[s,44] - x[s,35]; uy = y[s,44] - y[s,35]; n = sqrt(ux * ux + uy * uy); ux /= n; uy /= n
          ex = x[s,44] - x[s,35]; ey = y[s,44] - y[s,35]; nx = x[s,32] - x[s,35]; ny = y[s,32] - y[s,35]
          area = (ex * ny - ey * nx) / 2; if (area < 0) area = -area; k = sqrt(0.3 / area)
          for (i = 0; i < 59; i++) {
            dx = x[s,i] - cx; dy = y[s,i] - cy
            X[s,i] = k * (ux * dx + uy * dy); Y[s,i] = k * (-uy * dx + ux * dy)
          }
        } else {
          for (i = 0; i < 59; i++) { X[s,i] = x[s,i]; Y[s,i] = y[s,i] }
        }
      }
      iod = sqrt((X[1,35] - X[1,44]) ^ 2 + (Y[1,35] - Y[1,44]) ^ 2)
      first = part == "mouth" ? 47 : 0; sum = 0; m = 0
      for (i = first; i < 59; i++) { sum += sqrt((X[0,i] - X[1,i]) ^ 2 + (Y[0,i] - Y[1,i]) ^ 2); m++ }
      printf "%.4f", sum / m / iod
    }' "$1" "$2"
}

results="$out/results.txt"
normalize="${EVAL_NORMALIZE:-triangle}"
echo "normalisation on the way in: $normalize; NME as fraction of the IOD" | tee "$results"
printf "%-7s | %-23s | %-23s | %-23s\n" "" "image, all 59 points" "pose-normalised, all" "pose-normalised, mouth" | tee -a "$results"
printf "%-7s | %11s %11s | %11s %11s | %11s %11s\n" person retargeted neutral retargeted neutral retargeted neutral | tee -a "$results"
for row in "${people[@]}"; do
  read -r held _ _ _ <<<"$row"
  db="$out/loo-$held.sqlite"
  rm -f "$db" "$db-wal" "$db-shm"
  for other in "${people[@]}"; do
    read -r name _ _ _ <<<"$other"
    [ "$name" = "$held" ] && continue
    "$expcap" -q library add --db "$db" --expression smile --person "$name" --normalize "$normalize" \
      "$out/$name.track.csv" >/dev/null
  done
  "$expcap" -q library average --db "$db" --expression smile --frames 2 >/dev/null
  "$expcap" -q retarget --db "$db" --expression smile --face "$out/$held.neutral.csv" \
    -o "$out/$held.retarget.csv" --overlay "$out/$held.overlay.png" >/dev/null
  { head -1 "$out/$held.retarget.csv"; tail -1 "$out/$held.retarget.csv"; } >"$out/$held.apex.csv"
  r="$out/$held.apex.csv"; n="$out/$held.neutral.csv"; s="$out/$held.smile.csv"
  printf "%-7s | %11s %11s | %11s %11s | %11s %11s\n" "$held" \
    "$(nme "$r" "$s" image all)" "$(nme "$n" "$s" image all)" \
    "$(nme "$r" "$s" pose all)" "$(nme "$n" "$s" pose all)" \
    "$(nme "$r" "$s" pose mouth)" "$(nme "$n" "$s" pose mouth)" | tee -a "$results"
done
awk -F'[ |]+' 'NR > 3 { for (c = 2; c <= 7; c++) sum[c] += $c; k++ }
     END { printf "%-7s | %11.4f %11.4f | %11.4f %11.4f | %11.4f %11.4f   (%d people)\n", "mean",
           sum[2] / k, sum[3] / k, sum[4] / k, sum[5] / k, sum[6] / k, sum[7] / k, k }' "$results" | tee -a "$results"
