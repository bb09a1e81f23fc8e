# A project outside hsuv that uses the installed C++ library:
#   cmake -S tests/cmake_consumer -B build-consumer -DCMAKE_PREFIX_PATH=<hsuv install prefix>
cmake_minimum_required(VERSION 3.18)
project(hsuv_consumer LANGUAGES CXX)

find_package(hsuv CONFIG REQUIRED)

add_executable(hsuv_consumer main.cpp)
target_link_libraries(hsuv_consumer PRIVATE hsuv::hsuv_core)
