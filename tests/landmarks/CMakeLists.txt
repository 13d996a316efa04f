expcap_add_test(landmarks scheme SRCS scheme_test.cc shape_test.cc LINK expcap::landmarks)
expcap_add_test(landmarks formats SRCS formats_test.cc LINK expcap::landmarks nlohmann_json::nlohmann_json)
expcap_add_test(landmarks compare SRCS compare_test.cc LINK expcap::landmarks)
expcap_add_test(landmarks shape_model SRCS shape_model_test.cc LINK expcap::landmarks)
expcap_add_test(landmarks image_landmarks SRCS image_landmarks_test.cc LINK expcap::landmarks)
expcap_add_test(landmarks shape_checks SRCS shape_checks_test.cc
  LINK expcap::landmarks expcap::samples)
