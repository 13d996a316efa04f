expcap_add_library(normalize
  SRCS src/canonical.cc src/motion.cc src/motion_io.cc src/segments.cc src/json_util.cc
  PUBLIC_LINK expcap::base expcap::landmarks Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE_LINK Ceres::ceres)
