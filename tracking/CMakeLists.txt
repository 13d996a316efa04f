expcap_add_library(tracking
  SRCS src/face_detector.cc src/dlib_tracker.cc
    src/block_matcher.cc src/block_tracker.cc src/track_video.cc src/point_fusion.cc src/shape_cascade.cc
  PUBLIC_LINK expcap::landmarks expcap::capture expcap_opencv
  PRIVATE_LINK dlib::dlib)
target_compile_definitions(expcap_tracking PRIVATE EXPCAP_DLIB_MODEL="${EXPCAP_DLIB_MODEL}")
# The matcher's inner loops are float reductions: let the compiler vectorise them (no OpenMP
# runtime, only `#pragma omp simd`).
set_source_files_properties(src/block_matcher.cc src/shape_cascade.cc PROPERTIES COMPILE_OPTIONS "-fopenmp-simd")
