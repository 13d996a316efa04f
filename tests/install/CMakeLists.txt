# The installed package (issue 11): `cmake --install` into a temporary prefix, then a small program
# configured with find_package(expcap) against that prefix, built, and run.
# A sanitizer build (EXPCAP_SANITIZE, scripts/sanitize.sh) installs instrumented archives: the
# consumer is then compiled and linked with the same -fsanitize flags, or it cannot link them.
set(_consumer_flags "")
if(EXPCAP_SANITIZE)
  set(_consumer_flags "-fsanitize=address,undefined")
endif()
add_test(NAME install/FindPackageBuildsAndRuns
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR}
          -DCONSUMER_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/work
          -DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE}
          "-DCONSUMER_FLAGS=${_consumer_flags}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/run_install_test.cmake)
set_tests_properties(install/FindPackageBuildsAndRuns PROPERTIES TIMEOUT 900)
