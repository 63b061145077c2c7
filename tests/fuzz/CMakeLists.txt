# Fuzz targets of the file readers (docs/validation.md, "Fuzzing"). Built with
#   CC=clang CXX=clang++ cmake -S . -B build-fuzz -DGB_FUZZ=ON -DGB_BUILD_BENCHMARKS=OFF
#   cmake --build build-fuzz --target gb_fuzz
# With clang each target is a libFuzzer binary (-fsanitize=fuzzer,address,undefined); with
# another compiler it is the mutation loop of mutation_driver.cc under AddressSanitizer and
# UndefinedBehaviorSanitizer. The readers' sources are compiled here again with the same
# instrumentation, so the rest of the build keeps its flags.
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  set(GB_FUZZ_COMPILE -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined)
  set(GB_FUZZ_LINK -fsanitize=fuzzer,address,undefined)
  set(GB_FUZZ_DRIVER "")
  message(STATUS "Fuzz targets: libFuzzer (${CMAKE_CXX_COMPILER})")
else()
  set(GB_FUZZ_COMPILE -fsanitize=address,undefined -fno-sanitize-recover=undefined)
  set(GB_FUZZ_LINK -fsanitize=address,undefined)
  set(GB_FUZZ_DRIVER ${CMAKE_CURRENT_SOURCE_DIR}/mutation_driver.cc)
  message(STATUS "Fuzz targets: mutation loop (no clang; ${CMAKE_CXX_COMPILER_ID})")
endif()
list(APPEND GB_FUZZ_COMPILE -g -O2 -fno-omit-frame-pointer)

set(S ${PROJECT_SOURCE_DIR})
file(GLOB GB_FUZZ_DEM_SOURCES ${S}/dem/*.cc)
# The readers use no MPI: the Open MPI domain stays out (its header is not on clang's path).
list(FILTER GB_FUZZ_DEM_SOURCES EXCLUDE REGEX "mpi_domain\\.cc$")
add_library(gb_fuzz_readers STATIC ${GB_FUZZ_DEM_SOURCES} ${S}/io/stl.cc ${S}/io/data_file.cc
            ${S}/io/checkpoint.cc ${S}/analysis/lab_data.cc ${S}/analysis/shear_curve.cc
            ${S}/analysis/csv_fields.cc)
target_include_directories(gb_fuzz_readers PUBLIC ${S})
target_compile_options(gb_fuzz_readers PUBLIC ${GB_FUZZ_COMPILE})
target_link_libraries(gb_fuzz_readers PUBLIC ZLIB::ZLIB)
target_link_options(gb_fuzz_readers INTERFACE ${GB_FUZZ_LINK})

add_library(gb_fuzz_parameters STATIC ${S}/io/parameters.cc)
target_link_libraries(gb_fuzz_parameters PUBLIC gb_fuzz_readers)
gb_use_dealii(gb_fuzz_parameters)

add_custom_target(gb_fuzz)
foreach(t stl data_file prm lab_csv checkpoint)
  add_executable(fuzz_${t} fuzz_${t}.cc ${GB_FUZZ_DRIVER})
  target_link_libraries(fuzz_${t} PRIVATE gb_fuzz_readers)
  add_dependencies(gb_fuzz fuzz_${t})
endforeach()
target_link_libraries(fuzz_prm PRIVATE gb_fuzz_parameters)
