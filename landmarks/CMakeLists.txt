expcap_add_library(landmarks
  SRCS src/scheme.cc src/shape.cc src/formats.cc
  PUBLIC_LINK expcap::base Eigen3::Eigen
  PRIVATE_LINK nlohmann_json::nlohmann_json)
