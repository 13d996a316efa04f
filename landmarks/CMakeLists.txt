expcap_add_library(landmarks
  SRCS src/scheme.cc src/shape.cc src/formats.cc src/text_fields.cc src/compare.cc
    src/shape_checks.cc src/shape_model.cc src/image_landmarks.cc
  PUBLIC_LINK expcap::base Eigen3::Eigen nlohmann_json::nlohmann_json
)
