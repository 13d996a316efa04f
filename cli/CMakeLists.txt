# The expcap program. Each subcommand lives in its own <name>_command.cc and registers itself in
# commands.h; parsing happens here once and becomes the libraries' Options structs.
add_executable(expcap
  main.cc
  progress_bar.cc
  cli_util.cc
  probe_command.cc
  compare_command.cc
  synth_command.cc
  library_command.cc
  retarget_command.cc
  normalize_command.cc
  segment_command.cc
  plot_command.cc
  landmarks_command.cc
  track_command.cc
  batch_command.cc
  face_inputs.cc
  shape_model_command.cc
  speak_command.cc
  eigenspace_command.cc
  caricature_command.cc
  caricature_cli.cc
  animate_command.cc
  caricature_video_command.cc
)
# The compiled shape predictor (tracking/CMakeLists.txt) is built with the program.
if(TARGET expcap_cascade_file)
  add_dependencies(expcap expcap_cascade_file)
endif()
target_link_libraries(expcap PRIVATE expcap::base expcap::landmarks expcap::capture expcap::samples
  CLI11::CLI11 nlohmann_json::nlohmann_json)
target_link_libraries(expcap PRIVATE expcap::library)
target_link_libraries(expcap PRIVATE expcap::viz)
target_link_libraries(expcap PRIVATE expcap::tracking)
target_link_libraries(expcap PRIVATE expcap::normalize expcap::averaging)
target_link_libraries(expcap PRIVATE expcap::caricature expcap::animation)
target_compile_definitions(expcap PRIVATE EXPCAP_VERSION="${PROJECT_VERSION}")
expcap_set_warnings(expcap)
target_link_libraries(expcap PRIVATE expcap::batch)
target_link_libraries(expcap PRIVATE expcap::speech)
