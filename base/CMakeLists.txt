expcap_add_library(base SRCS src/atomic_file.cc src/error.cc)
