# speech tests: text rules against hand-written expectations, mouth shapes on generated and real
# faces, sequencing, synthesis and the `expcap speak` command.
expcap_add_test(speech text SRCS text_test.cc LINK expcap::speech)
expcap_add_test(speech mouth SRCS mouth_test.cc LINK expcap::speech expcap::samples expcap::normalize expcap::caricature)
# The real-caricature cases (shared data) caricature all 811 faces at up to 3x (~20 s at 3x at load 10;
# minutes before the sparse Adjust, and on a slower machine).
expcap_add_test(speech population SRCS population_test.cc LINK expcap::speech expcap::samples expcap::caricature
  TIMEOUT 1500)
expcap_add_test(speech synth SRCS synth_test.cc LINK expcap::speech expcap::samples expcap::caricature)
expcap_add_test(speech sequence SRCS sequence_test.cc LINK expcap::speech expcap::samples)
expcap_add_test(speech speak_cli SRCS speak_cli_test.cc
  LINK expcap::landmarks expcap::samples expcap::caricature expcap::speech expcap::capture nlohmann_json::nlohmann_json)
add_dependencies(speech_speak_cli expcap)
