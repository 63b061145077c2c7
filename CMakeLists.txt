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

# The sanitizer build instruments the project's own sources only (deal.II, PETSc, VTK and
# Open MPI are the installed libraries, not rebuilt). GB_SANITIZE_FLAGS is given to every
# project target after its own flags, so it replaces their -O2 / -O3 there: -O1 with line
# tables only (-g1) compiles the deal.II-heavy FE and coupling sources several times faster
# than -O3 under the sanitizers and keeps file:line in the reports.
set(GB_SANITIZE_FLAGS "-O1;-g1" CACHE STRING
    "Optimisation and debug flags of every project target in a GB_SANITIZE build (a ;-list; empty: the targets' own)")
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

include(GNUInstallDirs)
# Installed layout: headers under include/granular-boundaries, resources (lab tables,
# material cards, scenario inputs, plot scripts) under share/granular-boundaries.
set(GB_INSTALL_INCLUDEDIR ${CMAKE_INSTALL_INCLUDEDIR}/granular-boundaries)
set(GB_INSTALL_DATADIR ${CMAKE_INSTALL_DATADIR}/granular-boundaries)
set(GB_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/GranularBoundaries)

# Include path of a project library: the source tree when building, the installed headers
# when used through find_package(GranularBoundaries).
function(gb_library_includes target)
  target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                              $<INSTALL_INTERFACE:${GB_INSTALL_INCLUDEDIR}>)
endfunction()

# Sets up a target that uses deal.II (include paths, definitions, libraries; release variant).
function(gb_use_dealii target)
  target_include_directories(${target} SYSTEM PUBLIC ${DEAL_II_INCLUDE_DIRS})
  target_compile_definitions(${target} PUBLIC ${DEAL_II_USER_DEFINITIONS}
                                              ${DEAL_II_USER_DEFINITIONS_RELEASE})
  target_link_libraries(${target} PUBLIC ${DEAL_II_TARGET_RELEASE})
endfunction()

add_subdirectory(dem)
add_subdirectory(io)
add_subdirectory(lab)
add_subdirectory(fem)
add_subdirectory(coupling)
if(EXISTS ${PROJECT_SOURCE_DIR}/analysis/CMakeLists.txt)
  file(GLOB GB_ANALYSIS_CC ${PROJECT_SOURCE_DIR}/analysis/*.cc)
  if(GB_ANALYSIS_CC)
    add_subdirectory(analysis)
  endif()
endif()
add_subdirectory(scenarios)

# Installation: `cmake --install build --prefix PREFIX` puts the executables in PREFIX/bin,
# the libraries and headers with a CMake package (find_package(GranularBoundaries)), and the
# resources the executables look up (io/resources.h) in PREFIX/share/granular-boundaries.
set(GB_LIBRARIES dem io io_parameters lab)
foreach(t fem coupling lab_compliant analysis)
  if(TARGET ${t})
    list(APPEND GB_LIBRARIES ${t})
  endif()
endforeach()
install(TARGETS ${GB_LIBRARIES} EXPORT GranularBoundariesTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
foreach(room dem io lab fem coupling analysis)
  install(DIRECTORY ${room} DESTINATION ${GB_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")
endforeach()
foreach(exe direct_shear diagnose characterize settle dem_benchmark)
  if(TARGET ${exe})
    install(TARGETS ${exe} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
endforeach()
install(DIRECTORY data DESTINATION ${GB_INSTALL_DATADIR})
install(DIRECTORY scripts DESTINATION ${GB_INSTALL_DATADIR} FILES_MATCHING PATTERN "*.py")
install(DIRECTORY scenarios DESTINATION ${GB_INSTALL_DATADIR}
        FILES_MATCHING PATTERN "*.prm" PATTERN "*.lib")
install(EXPORT GranularBoundariesTargets NAMESPACE GranularBoundaries::
        DESTINATION ${GB_INSTALL_CMAKEDIR})
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/GranularBoundariesConfig.cmake.in
  ${PROJECT_BINARY_DIR}/GranularBoundariesConfig.cmake INSTALL_DESTINATION ${GB_INSTALL_CMAKEDIR})
install(FILES ${PROJECT_BINARY_DIR}/GranularBoundariesConfig.cmake DESTINATION ${GB_INSTALL_CMAKEDIR})

if(GB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# GB_SANITIZE_FLAGS last on every target of the project (after the targets' own options).
function(gb_sanitize_flags_below dir)
  get_property(targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  foreach(t ${targets})
    get_target_property(type ${t} TYPE)
    if(type MATCHES "^(EXECUTABLE|STATIC_LIBRARY|SHARED_LIBRARY|MODULE_LIBRARY|OBJECT_LIBRARY)$")
      target_compile_options(${t} PRIVATE ${GB_SANITIZE_FLAGS})
    endif()
  endforeach()
  get_property(subdirs DIRECTORY ${dir} PROPERTY SUBDIRECTORIES)
  foreach(d ${subdirs})
    gb_sanitize_flags_below(${d})
  endforeach()
endfunction()
if(GB_SANITIZE AND GB_SANITIZE_FLAGS)
  gb_sanitize_flags_below(${PROJECT_SOURCE_DIR})
endif()
