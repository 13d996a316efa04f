# The fuzz targets' readers on the findings kept in fuzz/regressions/<target>/ and on inputs the
# writers made (issue 12).
expcap_add_test(fuzz regressions SRCS fuzz_regressions_test.cc
  LINK expcap_fuzz_readers expcap::landmarks expcap::capture expcap::caricature expcap::samples expcap::speech)
target_compile_definitions(fuzz_regressions PRIVATE
  EXPCAP_FUZZ_REGRESSIONS="${PROJECT_SOURCE_DIR}/fuzz/regressions")
