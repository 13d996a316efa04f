expcap_add_test(caricature constraints SRCS constraints_test.cc
  LINK expcap::caricature expcap::landmarks nlohmann_json::nlohmann_json)
expcap_add_test(caricature hair SRCS hair_test.cc
  LINK expcap::caricature expcap::samples expcap::viz)
expcap_add_test(caricature eigenspace SRCS eigenspace_test.cc
  LINK expcap::caricature expcap::samples expcap::normalize)
expcap_add_test(caricature caricature SRCS caricature_test.cc
  LINK expcap::caricature expcap::samples)
expcap_add_test(caricature hair_real SRCS hair_real_test.cc
  LINK expcap::caricature expcap::capture expcap::tracking)
