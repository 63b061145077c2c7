cmake_minimum_required(VERSION 3.25)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

project(granular_boundaries LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(GB_NATIVE "Compile the DEM core for the build machine's CPU (-march=native)" ON)
option(GB_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(GB_BUILD_TESTS "Build the GoogleTest suite" ON)
option(GB_BUILD_BENCHMARKS "Build the benchmark programs" ON)

if(GB_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# deal.II 9.4 (built with PETSc, MPI and p4est), used for ParameterHandler and, in fem/,
# for the finite element bodies.
find_package(deal.II 9.4 REQUIRED HINTS ${DEAL_II_DIR} $ENV{DEAL_II_DIR})
foreach(feature PETSC MPI P4EST)
  if(NOT DEAL_II_WITH_${feature})
    message(FATAL_ERROR "deal.II must be built with ${feature}")
  endif()
endforeach()
if(NOT TARGET ${DEAL_II_TARGET_RELEASE})
  include(${DEAL_II_TARGET_CONFIG})
endif()
find_package(MPI REQUIRED COMPONENTS CXX)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(VTK 9 REQUIRED COMPONENTS IOXML CommonCore CommonDataModel)
find_package(ZLIB REQUIRED)
if(GB_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()

set(GB_WARNINGS -Wall -Wextra -Wno-unused-parameter)

# Compile flags for the speed-critical DEM core.
set(GB_FAST_FLAGS -O3)
if(GB_NATIVE)
  list(APPEND GB_FAST_FLAGS -march=native)
endif()

# Sets up a target that uses deal.II (include paths, definitions, libraries; release variant).
function(gb_use_dealii target)
  target_include_directories(${target} SYSTEM PUBLIC ${DEAL_II_INCLUDE_DIRS})
  target_compile_definitions(${target} PUBLIC ${DEAL_II_USER_DEFINITIONS}
                                              ${DEAL_II_USER_DEFINITIONS_RELEASE})
  target_link_libraries(${target} PUBLIC ${DEAL_II_TARGET_RELEASE})
endfunction()

add_subdirectory(dem)
add_subdirectory(fem)
add_subdirectory(coupling)
if(EXISTS ${PROJECT_SOURCE_DIR}/analysis/CMakeLists.txt)
  file(GLOB GB_ANALYSIS_CC ${PROJECT_SOURCE_DIR}/analysis/*.cc)
  if(GB_ANALYSIS_CC)
    add_subdirectory(analysis)
  endif()
endif()
add_subdirectory(scenarios)

if(GB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
