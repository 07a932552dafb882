# An outside project using the installed autotour package:
#   cmake -S examples/cpp -B build-example -DCMAKE_PREFIX_PATH=<autotour's install prefix>
#   cmake --build build-example && build-example/autotour_example data/sample/room.ply out.tour
cmake_minimum_required(VERSION 3.25)
project(autotour_example LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(autotour 0.1 CONFIG REQUIRED)

add_executable(autotour_example example.cc)
target_link_libraries(autotour_example PRIVATE autotour::autotour)
