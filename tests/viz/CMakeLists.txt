expcap_add_test(viz line_plot SRCS line_plot_test.cc LINK expcap::viz expcap::base)
expcap_add_test(viz draw_shape SRCS draw_shape_test.cc LINK expcap::viz expcap::base)
expcap_add_test(viz face_drawing SRCS face_drawing_test.cc LINK expcap::viz expcap::samples expcap::base)
