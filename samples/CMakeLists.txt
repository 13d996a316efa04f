expcap_add_library(samples
  SRCS src/synthetic.cc src/geometry.cc src/render_person.cc src/clip_generator.cc
       src/write_clip.cc
  PUBLIC_LINK expcap::base expcap::landmarks expcap::capture expcap_opencv
  PRIVATE_LINK nlohmann_json::nlohmann_json)
