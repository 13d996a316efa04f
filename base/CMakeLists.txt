# OpenSSL's libcrypto (Debian libssl-dev) for SHA-256, linked privately: no OpenSSL header leaks out.
find_package(OpenSSL 3 REQUIRED COMPONENTS Crypto)
# nlohmann's JSON (header-only) is public: text_file.h returns its json.
expcap_add_library(base SRCS src/atomic_file.cc src/error.cc src/sha256.cc src/data_path.cc
  src/text_file.cc src/two_lanes.cc
  PUBLIC_LINK nlohmann_json::nlohmann_json
  PRIVATE_LINK OpenSSL::Crypto)
# Where FindDataFile looks besides $EXPCAP_DATA_DIR: the installed models (share/expcap, see
# cmake/ExpcapInstall.cmake) and the source tree's models/ (so a build folder finds the shipped
# models without installing).
target_compile_definitions(expcap_base PRIVATE
  EXPCAP_INSTALL_DATA_DIR="${CMAKE_INSTALL_FULL_DATADIR}/expcap"
  EXPCAP_SOURCE_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
