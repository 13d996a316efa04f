# expcap_add_library(NAME SRCS ... PUBLIC_LINK ... PRIVATE_LINK ...)
#   Library expcap_<NAME> with alias expcap::<NAME>; public headers in <folder>/include.
#   Installed with its headers and exported as expcap::<NAME> (cmake/expcapConfig.cmake.in).
function(expcap_add_library NAME)
  cmake_parse_arguments(ARG "" "" "SRCS;PUBLIC_LINK;PRIVATE_LINK" ${ARGN})
  set(include_dir $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  if(ARG_SRCS)
    add_library(expcap_${NAME} STATIC ${ARG_SRCS})
    target_include_directories(expcap_${NAME} PUBLIC ${include_dir}
                               PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
    target_link_libraries(expcap_${NAME} PUBLIC ${ARG_PUBLIC_LINK} PRIVATE ${ARG_PRIVATE_LINK})
    expcap_set_warnings(expcap_${NAME})
  else()
    add_library(expcap_${NAME} INTERFACE)
    target_include_directories(expcap_${NAME} INTERFACE ${include_dir})
    target_link_libraries(expcap_${NAME} INTERFACE ${ARG_PUBLIC_LINK})
  endif()
  add_library(expcap::${NAME} ALIAS expcap_${NAME})
  set_target_properties(expcap_${NAME} PROPERTIES EXPORT_NAME ${NAME})
  install(TARGETS expcap_${NAME} EXPORT expcapTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
         )
endfunction()

function(expcap_set_warnings TARGET)
  target_compile_options(${TARGET} PRIVATE -Wall -Wextra -Wpedantic)
  # GCC 12 reports -Wrestrict falsely on std::string concatenation at -O2/-O3 (GCC bug 105329).
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    target_compile_options(${TARGET} PRIVATE -Wno-restrict)
  endif()
  if(EXPCAP_WERROR)
    target_compile_options(${TARGET} PRIVATE -Werror)
  endif()
endfunction()

# expcap_add_test(MODULE NAME SRCS ... LINK ... [LABELS ...])
#   One gtest binary per source group; each test case registered with ctest as <MODULE>/<Suite.Case>.
#   The shared-data folder and the expcap program's path are compiled into expcap_test_support
#   (environment variables EXPCAP_SHARED_DATA and EXPCAP_BIN override them).
function(expcap_add_test MODULE NAME)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SRCS;LINK" ${ARGN})
  set(target ${MODULE}_${NAME})
  add_executable(${target} ${ARG_SRCS})
  target_link_libraries(${target} PRIVATE ${ARG_LINK} expcap_test_support GTest::gtest GTest::gtest_main)
  expcap_set_warnings(${target})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  gtest_discover_tests(${target} TEST_PREFIX "${MODULE}/" DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT ${ARG_TIMEOUT})
endfunction()
