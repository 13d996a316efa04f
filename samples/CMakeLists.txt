expcap_add_library(samples
  SRCS src/synthetic.cc
  PUBLIC_LINK expcap::landmarks expcap::capture expcap_opencv)
