# batch tests: the manifest and shards, and `expcap batch` / `expcap library merge` end to end.
expcap_add_test(batch manifest SRCS manifest_test.cc LINK expcap::batch)
expcap_add_test(batch cli SRCS batch_cli_test.cc
  LINK expcap::library expcap::samples nlohmann_json::nlohmann_json)
add_dependencies(batch_cli expcap)
target_compile_definitions(batch_cli PRIVATE EXPCAP_TEST_BINARY="$<TARGET_FILE:expcap>")
expcap_add_test(batch schedule SRCS schedule_test.cc LINK expcap::batch expcap::samples)
