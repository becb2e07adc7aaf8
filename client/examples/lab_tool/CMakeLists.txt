# A lab tool that embeds ehatune: it is built against an installed ehatune (not as part of the
# ehatune build), the way a lab's own project would:
#
#   cmake --install <ehatune build> --prefix /opt/ehatune
#   cmake -S client/examples/lab_tool -B build-lab -DCMAKE_PREFIX_PATH=/opt/ehatune
#   cmake --build build-lab && ./build-lab/lab_tool http://127.0.0.1:8080
cmake_minimum_required(VERSION 3.25)
project(ehatune_lab_tool LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(ehatune 0.1 REQUIRED)

add_executable(lab_tool main.cpp)
target_link_libraries(lab_tool PRIVATE ehatune::client)
