expcap_add_library(caricature
  SRCS src/constraints.cc
  PUBLIC_LINK expcap::base expcap::landmarks Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE_LINK Ceres::ceres)
