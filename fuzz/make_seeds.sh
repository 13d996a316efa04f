#!/usr/bin/env bash
# Seed corpora of the fuzz targets, made from the project's own outputs only: small synthetic clips
# (`expcap synth`, 80x80) and the files the expcap commands write from them (track, normalize,
# library add/average/export); the video seeds are the synthetic clip, expcap's overlay video, and
# the same clip remuxed or re-encoded by the ffmpeg program into the other common containers and
# codecs the reader must handle. Nothing from shared/data.
#
#   bash fuzz/make_seeds.sh EXPCAP_BIN OUT_DIR      -> OUT_DIR/<target>/...
set -euo pipefail
BIN=$1
OUT=$2
W=$OUT/.work
rm -rf "$OUT"
mkdir -p "$W" "$OUT"/{track_csv,shapes_json,pts,motion_json,expression_json,library_json,library_csv,video,batch_manifest,landmarks_csv,shape_model_json,eigenspace_json,mouth_population_json,shape_cascade}
x() { "$BIN" -q "$@" > /dev/null; }
small=(--width 80 --height 80 --iod 20)
x synth -o "$W/clip" --people 2 --expressions happiness --frames 8 "${small[@]}" --seed 1
x synth -o "$W/short" --people 2 --expressions surprise --frames 3 "${small[@]}" --seed 2
clip=$W/clip/p00_happiness
short=$W/short/p00_surprise
x track "$clip.mp4" --init "$clip.truth.csv" -o "$W/track.json" --csv "$W/track.csv" \
  --overlay "$W/overlay.mp4" --max-frames 3

cp "$short.truth.csv" "$OUT/track_csv/truth.csv"
cp "$W/track.csv" "$OUT/track_csv/track.csv"
cp "$short.truth.json" "$OUT/shapes_json/truth.json"
cp "$W/track.json" "$OUT/shapes_json/track.json"

# .pts: the first frame of the truth, 59 points (the format WritePts writes).
awk -F, 'NR == 2 { print "version: 1"; print "n_points: 59"; print "{";
                   for (i = 0; i < 59; i++) print $(5 + i), $(64 + i); print "}" }' \
  "$short.truth.csv" > "$OUT/pts/truth.pts"

# An image landmarks CSV (`expcap landmarks`): the track CSV reader must recognise and refuse it.
if ffmpeg -loglevel error -y -i "$clip.mp4" -frames:v 1 "$W/frame.png" &&
   "$BIN" -q landmarks "$W/frame.png" --csv "$W/landmarks.csv" > /dev/null 2>&1; then
  cp "$W/landmarks.csv" "$OUT/track_csv/landmarks.csv"
fi

x normalize "$short.truth.json" -o "$OUT/motion_json/motion.json" --neutral first

db=$W/lib.sqlite
x library add --db "$db" --expression surprise --person p00 "$short.truth.json"
x library add --db "$db" --expression surprise --person p01 "$W/short/p01_surprise.truth.json"
x library average --db "$db" --expression surprise --frames 3 -o "$OUT/expression_json/average.json"
x library export --db "$db" --format json -o "$OUT/library_json/library.json"
x library export --db "$db" --format csv -o "$W/libcsv"
for f in library people entries entry_frames averages average_frames average_members; do
  cat "$W/libcsv/$f.csv"
  [ "$f" = average_members ] || echo "--expcap-fuzz-next-file--"
done > "$OUT/library_csv/library.txt"

# A batch manifest over the clips (the format README and batch/README.md describe).
{
  echo "video,person,expression,init,neutral,frames,tracker_options"
  echo "clip/p00_happiness.mp4,p00,happiness,clip/p00_happiness.truth.csv,first,2:6,--refit-every 0"
  echo "# a comment line"
  echo "\"short/p01_surprise.mp4\",p01,surprise,,auto,,"
} > "$OUT/batch_manifest/manifest.csv"
printf '0/2\nvideo,person,expression\nclip/p01_happiness.mp4,p01,happiness\n' \
  > "$OUT/batch_manifest/shard.csv"

# A caricature eigenspace (`expcap eigenspace build`) of a few generated faces.
x synth -o "$W/people" --people 5 --expressions neutral --frames 1 "${small[@]}" --head-motion 0 --seed 3
x eigenspace build "$W"/people/p*_neutral.truth.csv -o "$OUT/eigenspace_json/space.json" --digits 6
# speech's mouth population of those faces as caricatures of that eigenspace, on a 2 x 3 grid.
x eigenspace mouth-population "$W"/people/p*_neutral.truth.csv --space "$OUT/eigenspace_json/space.json" \
  --shape-grid 1,3 --arrangement-grid 1,2,3 --digits 6 -o "$OUT/mouth_population_json/population.json"
# An image landmarks CSV as `expcap landmarks` writes it: two faces from the truth (an image name
# with a comma, quoted) and an image without a face (success 0, empty coordinates).
awk -F, 'NR == 1 { printf "image,success"; for (i = 0; i < 59; i++) printf ",x_%d", i;
                   for (i = 0; i < 59; i++) printf ",y_%d", i; print "" }
         NR > 1 && NR < 4 { printf "\"frame %d, synth.png\",1", NR;
                            for (i = 0; i < 118; i++) printf ",%s", $(5 + i); print "" }
         END { printf "blank.png,0"; for (i = 0; i < 118; i++) printf ","; print "" }' \
  "$clip.truth.csv" > "$OUT/landmarks_csv/faces.csv"
if [ -f "$W/landmarks.csv" ]; then cp "$W/landmarks.csv" "$OUT/landmarks_csv/landmarks.csv"; fi

# A shape model (`expcap shape-model build`) of the same generated faces.
x shape-model build "$W"/people/p*_neutral.truth.csv --digits 6 -o "$OUT/shape_model_json/model.json"

v=$OUT/video
cp "$clip.mp4" "$v/synth.mp4"
cp "$W/overlay.mp4" "$v/overlay.mp4"
ff() { ffmpeg -loglevel error -y -i "$clip.mp4" "$@"; }
ff -c copy -movflags +faststart "$v/faststart.mp4"
ff -c copy "$v/copy.mkv"
ff -c copy "$v/copy.ts"
ff -c:v mpeg4 -q:v 8 "$v/mpeg4.avi"
ff -c:v mjpeg -q:v 10 "$v/mjpeg.avi"
ff -c:v ffv1 "$v/ffv1.mkv"
ff -c:v libvpx -b:v 100k "$v/vp8.webm"
# A compiled shape predictor cut to 2 levels of 2 trees (the build's writer, next to the program's
# build folder; skipped without it or without dlib's model).
writer=$(dirname "$BIN")/../tracking/expcap_write_cascade
model=/usr/share/dlib/shape_predictor_68_face_landmarks.dat
if [ -x "$writer" ] && [ -f "$model" ]; then
  "$writer" "$model" "$OUT/shape_cascade/small.cascade" 2 2
fi

rm -rf "$W"
echo "seeds: $(find "$OUT" -type f | wc -l) files in $OUT"

