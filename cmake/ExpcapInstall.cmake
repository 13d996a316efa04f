# Installing expcap (issue 11): `cmake --install BUILD [--prefix P]` puts the headers, the static
# libraries, the expcap program, the shipped models (share/expcap/, where base/data_path.h's
# FindDataFile looks) and a CMake package (lib/cmake/expcap: find_package(expcap)) in place;
# `make package` (CPack) makes a Debian package of the same.
include(CMakePackageConfigHelpers)

install(TARGETS expcap RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The OpenCV wrapper target the libraries link publicly.
install(TARGETS expcap_opencv EXPORT expcapTargets)
if(EXISTS "${PROJECT_SOURCE_DIR}/models")
  install(DIRECTORY "${PROJECT_SOURCE_DIR}/models/" DESTINATION ${CMAKE_INSTALL_DATADIR}/expcap)
endif()

# pkg-config imported targets the libraries link (PkgConfig::<NAME>) are re-made by the package's
# config with the same modules; a folder adding one lists it here.
set(EXPCAP_CONFIG_PKGCONFIG "")
foreach(dep "FFMPEG=libavformat libavcodec libswscale libswresample libavutil" "CAIRO=cairo>=1.16"
            "ESPEAK=espeak-ng" "MECAB=mecab")
  # Split at the first '=' (a REGEX REPLACE of "^[^=]*=" matches again after the first match and
  # turned "cairo>=1.16" into "1.16").
  string(FIND "${dep}" "=" eq)
  string(SUBSTRING "${dep}" 0 ${eq} name)
  math(EXPR after "${eq} + 1")
  string(SUBSTRING "${dep}" ${after} -1 modules)
  if(TARGET PkgConfig::${name})
    string(APPEND EXPCAP_CONFIG_PKGCONFIG
           "pkg_check_modules(${name} REQUIRED QUIET IMPORTED_TARGET ${modules})\n")
  endif()
endforeach()
set(EXPCAP_CONFIG_EXTRA "" CACHE INTERNAL "")

set(config_dir ${CMAKE_INSTALL_LIBDIR}/cmake/expcap)
install(EXPORT expcapTargets NAMESPACE expcap:: FILE expcapTargets.cmake DESTINATION ${config_dir})
configure_package_config_file(cmake/expcapConfig.cmake.in
  "${PROJECT_BINARY_DIR}/expcapConfig.cmake" INSTALL_DESTINATION ${config_dir}
  PATH_VARS CMAKE_INSTALL_BINDIR CMAKE_INSTALL_INCLUDEDIR)
write_basic_package_version_file("${PROJECT_BINARY_DIR}/expcapConfigVersion.cmake"
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES "${PROJECT_BINARY_DIR}/expcapConfig.cmake"
              "${PROJECT_BINARY_DIR}/expcapConfigVersion.cmake" DESTINATION ${config_dir})

# Debian package (`make package`): run-time dependencies from the program's shared libraries
# (dpkg-shlibdeps), plus dlib's shape-predictor model, which is data; the -dev packages a C++ user
# of find_package(expcap) needs are recommended.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME expcap)
set(CPACK_PACKAGE_VENDOR "expcap")
set(CPACK_PACKAGE_CONTACT "expcap maintainers <expcap@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "Facial expressions from video onto caricatures (Kaneko and Meguro): program and C++ libraries")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "libdlib-data")
# Runtime: the shared libraries come from dpkg-shlibdeps; the IPA dictionary is data MeCab needs to
# read kanji (`expcap speak`), so it is recommended. Build against the installed package
# (find_package(expcap), see expcapConfig.cmake): the -dev packages its config looks for.
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS
    "mecab-ipadic-utf8, libopencv-dev, libeigen3-dev, libceres-dev, nlohmann-json3-dev, libsqlitecpp-dev, libdlib-dev, libssl-dev, libavformat-dev, libavcodec-dev, libswscale-dev, libswresample-dev, libavutil-dev, libcairo2-dev, libespeak-ng-dev, libmecab-dev, pkg-config, cmake")
include(CPack)
