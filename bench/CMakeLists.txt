# Google Benchmark programs and whole-run scripts; see bench/README.md.

# Decode-only throughput (capture): the baseline for the tracking benchmarks.
add_executable(decode_bench decode_bench.cc)
target_link_libraries(decode_bench PRIVATE expcap::capture benchmark::benchmark)
expcap_set_warnings(decode_bench)

# dlib per frame on the real clips (detect+predict, predict-only, the DlibTrackVideo baseline,
# colour segmentation) and on the synthetic faces: a plain timed loop printing ms/frame.
add_executable(dlib_bench dlib_bench.cc)
target_link_libraries(dlib_bench PRIVATE expcap::tracking expcap::capture expcap::samples)
expcap_set_warnings(dlib_bench)

# Block-matching tracker per frame vs OpenCV pyramidal LK and dlib on the same in-memory frames.
add_executable(track_bench track_bench.cc)
target_link_libraries(track_bench PRIVATE expcap::tracking expcap::capture expcap::samples
  benchmark::benchmark)
expcap_set_warnings(track_bench)

# Face drawing per 512 x 512 frame (Cairo) vs OpenCV polylines, for the animation's frame budget.
add_executable(face_drawing_bench face_drawing_bench.cc)
target_link_libraries(face_drawing_bench PRIVATE expcap::viz expcap::samples benchmark::benchmark)
expcap_set_warnings(face_drawing_bench)

# Merge constraints over real annotated faces at 1x/2x/3x classic exaggeration (issue 8).
add_executable(constraints_eval constraints_eval.cc)
target_link_libraries(constraints_eval PRIVATE expcap::caricature expcap::landmarks expcap::viz
  expcap_opencv)
expcap_set_warnings(constraints_eval)

# OpenCV pyramidal LK as a whole run writing a track CSV (the LK row of bench/compare.sh).
add_executable(lk_track lk_track.cc)
target_link_libraries(lk_track PRIVATE expcap::tracking expcap::capture expcap::landmarks)
expcap_set_warnings(lk_track)
# The eigenspace caricature over real annotated faces at 1x/2x/3x against the uniform baseline:
# violations before/after the merge adjustment, worst cases (scripts/eval_caricature.sh).
add_executable(caricature_eval caricature_eval.cc)
target_link_libraries(caricature_eval PRIVATE expcap::caricature expcap::landmarks expcap::viz
  nlohmann_json::nlohmann_json)
expcap_set_warnings(caricature_eval)
# caricature::Adjust alone on the merges of real annotated faces at 1x/2x/3x (its speed).
add_executable(adjust_bench adjust_bench.cc)
target_link_libraries(adjust_bench PRIVATE expcap::caricature expcap::landmarks)
expcap_set_warnings(adjust_bench)
