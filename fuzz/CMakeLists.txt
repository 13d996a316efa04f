# The readers every fuzz target drives (fuzz_readers.h), always built: the regression test of the
# findings (tests/fuzz/) uses them in every configuration. The libFuzzer binaries need
# EXPCAP_BUILD_FUZZ=ON in a clang build folder of their own (scripts/fuzz.sh); there
# `cmake --build B --target fuzzers` builds them and only the libraries they read with.
add_library(expcap_fuzz_readers STATIC fuzz_input.cc fuzz_readers.cc)
target_include_directories(expcap_fuzz_readers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(expcap_fuzz_readers PUBLIC expcap::base
  PRIVATE expcap::landmarks expcap::normalize expcap::averaging expcap::library expcap::capture
          expcap::batch expcap::caricature expcap::speech expcap::tracking)
expcap_set_warnings(expcap_fuzz_readers)

if(EXPCAP_BUILD_FUZZ)
  add_custom_target(fuzzers)
  # One binary a reader, fuzz_<name>; the names are those of ReaderTargets() in fuzz_readers.cc.
  foreach(name track_csv shapes_json pts motion_json expression_json library_json library_csv video
          batch_manifest landmarks_csv shape_model_json eigenspace_json mouth_population_json
          shape_cascade)
    add_executable(fuzz_${name} fuzz_main.cc)
    target_link_libraries(fuzz_${name} PRIVATE expcap_fuzz_readers)
    target_compile_definitions(fuzz_${name} PRIVATE EXPCAP_FUZZ_TARGET="${name}")
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    expcap_set_warnings(fuzz_${name})
    add_dependencies(fuzzers fuzz_${name})
  endforeach()
endif()
