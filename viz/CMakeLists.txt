# Cairo draws every picture of viz/ (plots, face drawings, contact sheets: PNG, SVG, PDF); linked
# PRIVATE, so no Cairo header leaves viz/src. GLOBAL: the static library's link dependency is
# named in the folders of its users too.
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET GLOBAL cairo>=1.16)
expcap_add_library(viz
  SRCS src/cairo_canvas.cc src/line_plot.cc src/draw_shape.cc src/face_drawing.cc
  PUBLIC_LINK expcap::landmarks expcap_opencv
  PRIVATE_LINK expcap::base PkgConfig::CAIRO)
