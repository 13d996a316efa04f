# cmake -DBUILD_DIR=... -DCONSUMER_DIR=... -DWORK_DIR=... [-DCONSUMER_FLAGS=...] -P run_install_test.cmake
file(REMOVE_RECURSE "${WORK_DIR}")
set(prefix "${WORK_DIR}/prefix")

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  set(run_output "${out}" PARENT_SCOPE)
endfunction()

run(${CMAKE_COMMAND} --install "${BUILD_DIR}" --prefix "${prefix}")
foreach(f bin/expcap include/expcap/base/error.h include/expcap/library/library.h
          include/expcap/batch/batch.h lib/libexpcap_base.a lib/libexpcap_library.a
          lib/cmake/expcap/expcapConfig.cmake lib/cmake/expcap/expcapTargets.cmake)
  if(NOT EXISTS "${prefix}/${f}")
    message(FATAL_ERROR "not installed: ${prefix}/${f}")
  endif()
endforeach()
# No source or build path leaks into the installed package files (it must work once moved).
file(READ "${prefix}/lib/cmake/expcap/expcapTargets.cmake" targets)
if(targets MATCHES "${BUILD_DIR}")
  message(FATAL_ERROR "expcapTargets.cmake refers to the build folder ${BUILD_DIR}")
endif()

run("${prefix}/bin/expcap" --version)
if(NOT run_output MATCHES "^expcap [0-9]")
  message(FATAL_ERROR "installed expcap --version printed: ${run_output}")
endif()

run(${CMAKE_COMMAND} -S "${CONSUMER_DIR}" -B "${WORK_DIR}/consumer"
    -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE}
    "-DCMAKE_CXX_FLAGS=${CONSUMER_FLAGS}" "-DCMAKE_EXE_LINKER_FLAGS=${CONSUMER_FLAGS}")
run(${CMAKE_COMMAND} --build "${WORK_DIR}/consumer" -j2)
run("${WORK_DIR}/consumer/consumer" "${WORK_DIR}")
message(STATUS "consumer printed: ${run_output}")
if(NOT run_output MATCHES "sha256\\(abc\\)=ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad")
  message(FATAL_ERROR "unexpected consumer output: ${run_output}")
endif()
if(NOT run_output MATCHES "library entries=1 frames=3")
  message(FATAL_ERROR "unexpected consumer output: ${run_output}")
endif()
if(NOT run_output MATCHES "video 64x48 frames=4")
  message(FATAL_ERROR "unexpected consumer output: ${run_output}")
endif()
