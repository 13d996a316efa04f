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
# The default shape predictor compiled (16-bit leaves, the arrays a fit reads: shape_cascade.h),
# written at build time: reading it instead of dlib's file saves 0.25-0.3 s CPU a run. It is made
# by a program that links this library, so it is part of `all` (not a dependency of the library).
if(EXISTS ${EXPCAP_DLIB_MODEL})
add_executable(expcap_write_cascade src/write_cascade_main.cc)
target_link_libraries(expcap_write_cascade PRIVATE expcap::tracking)
expcap_set_warnings(expcap_write_cascade)
get_filename_component(EXPCAP_DLIB_MODEL_STEM ${EXPCAP_DLIB_MODEL} NAME_WE)
set(EXPCAP_CASCADE_FILE ${PROJECT_BINARY_DIR}/models/${EXPCAP_DLIB_MODEL_STEM}.cascade)
add_custom_command(OUTPUT ${EXPCAP_CASCADE_FILE}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/models
  COMMAND expcap_write_cascade ${EXPCAP_DLIB_MODEL} ${EXPCAP_CASCADE_FILE}
  DEPENDS expcap_write_cascade ${EXPCAP_DLIB_MODEL} VERBATIM)
add_custom_target(expcap_cascade_file ALL DEPENDS ${EXPCAP_CASCADE_FILE})
install(FILES ${EXPCAP_CASCADE_FILE} DESTINATION ${CMAKE_INSTALL_DATADIR}/expcap)
endif()
