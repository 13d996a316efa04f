expcap_add_library(viz
  SRCS src/canvas.cc src/line_plot.cc src/draw_shape.cc
  PUBLIC_LINK expcap::landmarks expcap_opencv
  PRIVATE_LINK expcap::base)
