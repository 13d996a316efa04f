# samples tests: the synthetic clips' ground truth checked against their own pixels, written clips
# read back, and the `expcap synth` command.
expcap_add_test(samples synthetic SRCS synthetic_test.cc LINK expcap::samples)
expcap_add_test(samples write_clip SRCS write_clip_test.cc
  LINK expcap::samples nlohmann_json::nlohmann_json)
add_dependencies(samples_write_clip expcap)
