# tracking tests
expcap_add_test(tracking block_core SRCS block_matcher_test.cc block_tracker_test.cc
  point_fusion_test.cc
  LINK expcap::tracking)
expcap_add_test(tracking face_detector SRCS face_detector_test.cc dlib_tracker_test.cc
  LINK expcap::tracking expcap::capture expcap::samples)
expcap_add_test(tracking shape_cascade SRCS shape_cascade_test.cc
  LINK expcap::tracking expcap::capture expcap::samples dlib::dlib)
expcap_add_test(tracking track_synthetic SRCS track_synthetic_test.cc contour_check_test.cc
  shape_constraint_test.cc
  LINK expcap::tracking expcap::samples)
expcap_add_test(tracking track_real SRCS track_real_test.cc LINK expcap::tracking)
expcap_add_test(tracking track_photo SRCS track_photo_test.cc
  LINK expcap::tracking expcap::capture expcap::samples)
