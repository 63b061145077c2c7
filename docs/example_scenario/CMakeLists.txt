# A new apparatus written against the installed library:
#   cmake -S docs/example_scenario -B build-example -DCMAKE_PREFIX_PATH=<install prefix>
cmake_minimum_required(VERSION 3.25)
project(oedometer_example LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(GranularBoundaries REQUIRED)
add_executable(oedometer oedometer.cc)
target_link_libraries(oedometer PRIVATE GranularBoundaries::lab)
