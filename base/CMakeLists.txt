# OpenSSL's libcrypto (Debian libssl-dev) for SHA-256, linked privately: no OpenSSL header leaks out.
find_package(OpenSSL 3 REQUIRED COMPONENTS Crypto)
expcap_add_library(base SRCS src/atomic_file.cc src/error.cc src/sha256.cc
  PRIVATE_LINK OpenSSL::Crypto)
