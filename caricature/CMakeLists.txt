expcap_add_library(caricature
  SRCS src/constraints.cc src/hair.cc src/thin_plate_spline.cc
  PUBLIC_LINK expcap::base expcap::landmarks expcap::capture expcap::viz Eigen3::Eigen
              nlohmann_json::nlohmann_json expcap_opencv
  PRIVATE_LINK Ceres::ceres)
