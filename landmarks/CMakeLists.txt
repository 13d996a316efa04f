expcap_add_library(landmarks
  SRCS src/scheme.cc src/shape.cc src/formats.cc src/text_fields.cc src/compare.cc
    src/shape_checks.cc
  PUBLIC_LINK expcap::base Eigen3::Eigen
  PRIVATE_LINK nlohmann_json::nlohmann_json)
