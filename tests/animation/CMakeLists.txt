# animation tests (paper 6.3): motion scaled to the exaggeration, own motion reproduced,
# extrapolation, head motion, frames drawn and written.
expcap_add_test(animation animation
  SRCS motion_scaling_test.cc animate_test.cc frame_output_test.cc render_test.cc
  LINK expcap::animation expcap::caricature expcap::samples expcap::capture)
# issue 9: the four expressions on caricatures of the 811 real shapes (skips without shared data)
expcap_add_test(animation real_shapes SRCS real_shapes_test.cc
  LINK expcap::animation expcap::caricature expcap::samples expcap::landmarks)
