expcap_add_library(tracking
  SRCS src/face_detector.cc src/dlib_tracker.cc
    src/block_matcher.cc src/block_tracker.cc src/track_video.cc src/point_fusion.cc src/shape_cascade.cc
  PUBLIC_LINK expcap::landmarks expcap::capture expcap_opencv
  PRIVATE_LINK dlib::dlib)
target_compile_definitions(expcap_tracking PRIVATE EXPCAP_DLIB_MODEL="${EXPCAP_DLIB_MODEL}")
# The matcher's inner loops are float reductions: let the compiler vectorise them (no OpenMP
# runtime, only `#pragma omp simd`).
set_source_files_properties(src/block_matcher.cc src/shape_cascade.cc PROPERTIES COMPILE_OPTIONS "-fopenmp-simd")
# dlib's face detector in its plain serialisation, written at build time (decoding dlib's embedded
# compressed copy costs 0.3-0.4 s CPU per run; face_detector.cc reads this file when present).
add_executable(expcap_write_face_detector src/write_face_detector_main.cc)
target_link_libraries(expcap_write_face_detector PRIVATE expcap::base dlib::dlib)
expcap_set_warnings(expcap_write_face_detector)
set(EXPCAP_FACE_DETECTOR_FILE ${PROJECT_BINARY_DIR}/models/frontal_face_detector.dat)
add_custom_command(OUTPUT ${EXPCAP_FACE_DETECTOR_FILE}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/models
  COMMAND expcap_write_face_detector ${EXPCAP_FACE_DETECTOR_FILE}
  DEPENDS expcap_write_face_detector VERBATIM)
add_custom_target(expcap_face_detector_file DEPENDS ${EXPCAP_FACE_DETECTOR_FILE})
add_dependencies(expcap_tracking expcap_face_detector_file)
target_compile_definitions(expcap_tracking PRIVATE
  EXPCAP_BUILD_MODELS_DIR="${PROJECT_BINARY_DIR}/models")
install(FILES ${EXPCAP_FACE_DETECTOR_FILE} DESTINATION ${CMAKE_INSTALL_DATADIR}/expcap)
