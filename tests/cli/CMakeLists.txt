# end-to-end tests of the expcap program; each engineer adds their own file here
expcap_add_test(cli compare SRCS compare_cli_test.cc
  LINK expcap::landmarks expcap_opencv nlohmann_json::nlohmann_json)
add_dependencies(cli_compare expcap)
# ctest drops the second ENVIRONMENT entry (EXPCAP_BIN) of expcap_add_test; compile the path in.
target_compile_definitions(cli_compare PRIVATE EXPCAP_TEST_BINARY="$<TARGET_FILE:expcap>")
expcap_add_test(cli landmarks SRCS landmarks_cli_test.cc
  LINK expcap::capture expcap_opencv)
add_dependencies(cli_landmarks expcap)
expcap_add_test(cli library SRCS library_cli_test.cc LINK expcap::library expcap::samples)
add_dependencies(cli_library expcap)
target_compile_definitions(cli_library PRIVATE EXPCAP_TEST_BINARY="$<TARGET_FILE:expcap>"
  EXPCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
expcap_add_test(cli track SRCS track_cli_test.cc
  LINK expcap::capture expcap::landmarks expcap::samples expcap_opencv)
add_dependencies(cli_track expcap)
target_compile_definitions(cli_track PRIVATE EXPCAP_TEST_BINARY="$<TARGET_FILE:expcap>")
expcap_add_test(cli qa SRCS qa_cli_test.cc
  LINK expcap::landmarks expcap::library expcap::samples expcap_opencv)
add_dependencies(cli_qa expcap)
target_compile_definitions(cli_qa PRIVATE EXPCAP_TEST_BINARY="$<TARGET_FILE:expcap>")
expcap_add_test(cli autorotate SRCS autorotate_cli_test.cc
  LINK expcap::capture expcap::landmarks expcap::samples expcap_opencv nlohmann_json::nlohmann_json)
add_dependencies(cli_autorotate expcap)
target_compile_definitions(cli_autorotate PRIVATE EXPCAP_TEST_BINARY="$<TARGET_FILE:expcap>")
expcap_add_test(cli shape_model SRCS shape_model_cli_test.cc LINK expcap::landmarks expcap::samples)
add_dependencies(cli_shape_model expcap)
target_compile_definitions(cli_shape_model PRIVATE EXPCAP_TEST_BINARY="$<TARGET_FILE:expcap>")
# issue 12: the damaged-video corpus through every command that reads video
expcap_add_test(cli damaged_video SRCS damaged_video_cli_test.cc
  LINK expcap::capture expcap::landmarks expcap_opencv nlohmann_json::nlohmann_json)
add_dependencies(cli_damaged_video expcap)
target_compile_definitions(cli_damaged_video PRIVATE EXPCAP_TEST_BINARY="$<TARGET_FILE:expcap>")
# issue 8: eigenspace build/show and caricature
expcap_add_test(cli caricature SRCS caricature_cli_test.cc
  LINK expcap::caricature expcap::landmarks expcap::samples expcap_opencv nlohmann_json::nlohmann_json)
add_dependencies(cli_caricature expcap)
target_compile_definitions(cli_caricature PRIVATE EXPCAP_TEST_BINARY="$<TARGET_FILE:expcap>")
# issue 9: animate and caricature-video
expcap_add_test(cli animate SRCS animate_cli_test.cc
  LINK expcap::capture expcap::landmarks expcap::normalize expcap::samples expcap_opencv)
add_dependencies(cli_animate expcap)
target_compile_definitions(cli_animate PRIVATE EXPCAP_TEST_BINARY="$<TARGET_FILE:expcap>")
# issue 7: synth --photo
expcap_add_test(cli synth SRCS synth_cli_test.cc
  LINK expcap::landmarks expcap::samples expcap_opencv nlohmann_json::nlohmann_json)
add_dependencies(cli_synth expcap)
target_compile_definitions(cli_synth PRIVATE EXPCAP_TEST_BINARY="$<TARGET_FILE:expcap>")
