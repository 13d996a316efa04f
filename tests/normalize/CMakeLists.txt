# normalize tests (paper 6.2 step 1): canonical frame, invariance, motion, segments.
expcap_add_test(normalize canonical SRCS canonical_test.cc LINK expcap::normalize expcap::samples)
expcap_add_test(normalize motion SRCS motion_test.cc segments_test.cc
  LINK expcap::normalize expcap::samples)
expcap_add_test(normalize cli SRCS cli_test.cc LINK expcap::normalize expcap::samples)
add_dependencies(normalize_cli expcap)
