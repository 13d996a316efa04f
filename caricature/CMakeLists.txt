expcap_add_library(caricature
  SRCS src/constraints.cc src/hair.cc src/thin_plate_spline.cc
       src/face_model.cc src/eigenspace.cc src/caricature.cc
  PUBLIC_LINK expcap::base expcap::landmarks expcap::capture expcap::viz expcap::normalize Eigen3::Eigen
              nlohmann_json::nlohmann_json expcap_opencv
  PRIVATE_LINK Ceres::ceres)
