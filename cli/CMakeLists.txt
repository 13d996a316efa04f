# The expcap program. Each subcommand lives in its own <name>_command.cc and registers itself in
# commands.h; parsing happens here once and becomes the libraries' Options structs.
add_executable(expcap
  main.cc
  progress_bar.cc
  probe_command.cc
  synth_command.cc
)
target_link_libraries(expcap PRIVATE expcap::base expcap::landmarks expcap::capture expcap::samples
  CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(expcap PRIVATE EXPCAP_VERSION="${PROJECT_VERSION}")
expcap_set_warnings(expcap)
