expcap_add_library(library
  SRCS src/library.cc src/ingest.cc src/exchange.cc src/schema.cc src/blob.cc src/time_util.cc
       src/merge.cc
  PUBLIC_LINK expcap::averaging expcap::normalize expcap::landmarks
  PRIVATE_LINK SQLiteCpp nlohmann_json::nlohmann_json)
target_compile_definitions(expcap_library PRIVATE EXPCAP_LIBRARY_VERSION="${PROJECT_VERSION}")
