cmake_minimum_required(VERSION 3.22)
project(expcap VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(EXPCAP_WERROR "Treat warnings as errors (on in CI)" OFF)
option(EXPCAP_BUILD_TESTS "Build the tests" ON)
option(EXPCAP_BUILD_BENCH "Build the benchmarks" ON)

# ccache when present: the same sources get built in several build folders during development.
find_program(EXPCAP_CCACHE ccache)
# CCACHE_BASEDIR = the source tree: paths inside it are hashed relative to it, so a clone in another
# folder (CI's, a git worktree) reuses the objects of this one.
if(EXPCAP_CCACHE)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${CMAKE_SOURCE_DIR}
      ${EXPCAP_CCACHE})
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(ExpcapHelpers)
include(GNUInstallDirs)  # install layout (cmake/ExpcapInstall.cmake)
include(ExpcapHardening)  # EXPCAP_SANITIZE, EXPCAP_BUILD_FUZZ (issue 12)

# Dependencies: Debian packages only, as imported targets (see README, "Dependencies").
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs video calib3d)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres 2 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(SQLiteCpp REQUIRED)
find_package(dlib REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFMPEG REQUIRED IMPORTED_TARGET libavformat libavcodec libswscale libswresample
                  libavutil)
if(EXPCAP_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
endif()
if(EXPCAP_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()

# OpenCV's config exports a plain variable list; wrap it once as an interface target.
add_library(expcap_opencv INTERFACE)
target_link_libraries(expcap_opencv INTERFACE ${OpenCV_LIBS})
target_include_directories(expcap_opencv SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})

set(EXPCAP_DLIB_MODEL "/usr/share/dlib/shape_predictor_68_face_landmarks.dat" CACHE FILEPATH
    "dlib's 68-point shape predictor (Debian package libdlib-data)")

# Layers, bottom to top; a lower one never includes a higher one:
#   base -> landmarks, capture, viz -> samples, tracking -> normalize -> averaging -> library
#   -> caricature -> animation, speech -> batch -> cli
add_subdirectory(base)
add_subdirectory(landmarks)
add_subdirectory(capture)
add_subdirectory(samples)
foreach(dir viz tracking normalize averaging library caricature animation speech batch)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt")
    add_subdirectory(${dir})
  endif()
endforeach()
add_subdirectory(cli)
include(ExpcapInstall)  # cmake --install, find_package(expcap), make package (issue 11)
add_subdirectory(fuzz)  # the readers of the fuzz targets; the fuzzers need EXPCAP_BUILD_FUZZ
if(EXPCAP_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(EXPCAP_BUILD_BENCH)
  add_subdirectory(bench)
endif()
