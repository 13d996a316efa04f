# Tests mirror the library folders; ctest names are <module>/<Suite.Case>, so `ctest -R tracking/`
# runs one module. Tests that use ../shared/data skip with a message when it is absent.
get_filename_component(_shared "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)
set(EXPCAP_SHARED_DATA "${_shared}" CACHE PATH "Real data for optional tests (shared/data)")

add_library(expcap_test_support STATIC support/test_support.cc)
target_include_directories(expcap_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(expcap_test_support PUBLIC GTest::gtest)
target_compile_definitions(expcap_test_support PRIVATE
  EXPCAP_SHARED_DATA_DEFAULT="${EXPCAP_SHARED_DATA}"
  EXPCAP_BIN_DEFAULT="${CMAKE_BINARY_DIR}/cli/expcap")
include(GoogleTest)

foreach(dir base landmarks capture viz samples tracking normalize averaging library caricature animation speech batch cli fuzz)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt")
    add_subdirectory(${dir})
  endif()
endforeach()
add_subdirectory(install)  # the installed package (issue 11)
