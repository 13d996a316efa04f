# A C++ user of the installed expcap package (tests/install): only find_package(expcap).
cmake_minimum_required(VERSION 3.22)
project(expcap_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(expcap 0.1 REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE expcap::library expcap::capture expcap::base)
