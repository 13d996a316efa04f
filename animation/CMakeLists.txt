# Expressions on caricatures (paper 6.2 step 3, 6.3): motion scaled to each part's exaggeration,
# extrapolation, head motion, constraints on every frame, frames drawn and written.
expcap_add_library(animation
  SRCS src/motion_scaling.cc src/animate.cc src/frame_output.cc src/render.cc
  PUBLIC_LINK expcap::averaging expcap::normalize expcap::landmarks expcap::caricature
              expcap::viz expcap_opencv
  PRIVATE_LINK expcap::capture)
