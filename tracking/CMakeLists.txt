expcap_add_library(tracking
  SRCS src/face_detector.cc src/dlib_tracker.cc
  PUBLIC_LINK expcap::landmarks expcap::capture expcap_opencv
  PRIVATE_LINK dlib::dlib Ceres::ceres)
target_compile_definitions(expcap_tracking PRIVATE EXPCAP_DLIB_MODEL="${EXPCAP_DLIB_MODEL}")
