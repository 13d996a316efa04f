expcap_add_library(averaging
  SRCS src/expression.cc src/align.cc src/average.cc src/retarget.cc
  PUBLIC_LINK expcap::normalize
  PRIVATE_LINK nlohmann_json::nlohmann_json)
