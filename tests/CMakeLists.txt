include(GoogleTest)

# One binary for the DEM core; each test_*.cc adds its suites.
file(GLOB DEM_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/dem/test_*.cc)
add_executable(dem_tests ${DEM_TEST_SOURCES})
target_compile_options(dem_tests PRIVATE ${GB_WARNINGS} -O2)
target_link_libraries(dem_tests PRIVATE dem dem_parameters GTest::gtest GTest::gtest_main
                                        ${VTK_LIBRARIES})
target_compile_definitions(dem_tests PRIVATE
  GB_SOURCE_DIR="${PROJECT_SOURCE_DIR}" GB_BINARY_DIR="${PROJECT_BINARY_DIR}")
gtest_discover_tests(dem_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS dem)

# One binary for the analysis library.
file(GLOB ANALYSIS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/analysis/test_*.cc)
if(ANALYSIS_TEST_SOURCES AND TARGET analysis)
  add_executable(analysis_tests ${ANALYSIS_TEST_SOURCES})
  target_compile_options(analysis_tests PRIVATE ${GB_WARNINGS})
  target_link_libraries(analysis_tests PRIVATE analysis GTest::gtest GTest::gtest_main)
  target_compile_definitions(analysis_tests PRIVATE GB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(analysis_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "analysis;dem")
endif()

# Loads .pvd series with VTK's XML readers (used by the end-to-end tests).
add_executable(check_vtk_series tools/check_vtk_series.cc)
target_link_libraries(check_vtk_series PRIVATE ${VTK_LIBRARIES})

# End-to-end: the settle executable runs and leaves series that VTK loads.
set(GB_TEST_WORK ${CMAKE_CURRENT_BINARY_DIR}/work)
file(MAKE_DIRECTORY ${GB_TEST_WORK})
add_test(NAME settle.runs COMMAND settle ${CMAKE_CURRENT_SOURCE_DIR}/inputs/settle_smoke.prm
         WORKING_DIRECTORY ${GB_TEST_WORK})
set_tests_properties(settle.runs PROPERTIES FIXTURES_SETUP settle_output LABELS scenario)
foreach(series scene particles contacts walls)
  add_test(NAME settle.vtk_loads.${series}
           COMMAND check_vtk_series ${GB_TEST_WORK}/settle_smoke_out/${series}.pvd 4)
  set_tests_properties(settle.vtk_loads.${series} PROPERTIES FIXTURES_REQUIRED settle_output LABELS scenario)
endforeach()

# Bad input: a one-line error naming the file and the entry or line, non-zero exit, and
# nothing run or written.
set(GB_IN ${CMAKE_CURRENT_SOURCE_DIR}/inputs)
set(GB_EXPECT ${CMAKE_CURRENT_SOURCE_DIR}/expect_error.sh)
function(gb_bad_input name regex)
  add_test(NAME bad_input.${name} COMMAND ${GB_EXPECT} ${regex} ${ARGN}
           WORKING_DIRECTORY ${GB_TEST_WORK})
  set_tests_properties(bad_input.${name} PROPERTIES LABELS bad_input)
endfunction()
gb_bad_input(unknown_prm_entry "[Ll]ine <3> of file <.*unknown_entry\\.prm>.*time stpe"
             --no-folder output -- $<TARGET_FILE:settle> ${GB_IN}/unknown_entry.prm)
gb_bad_input(value_out_of_range "[Ll]ine <3> of file <.*out_of_range\\.prm>.*2\\.5.*safety factor.*Double 1e-06\\.\\.\\.1"
             --no-folder output -- $<TARGET_FILE:settle> ${GB_IN}/out_of_range.prm)
gb_bad_input(time_step_above_rayleigh "Time/time step = 1e-05 s exceeds the Rayleigh time step"
             --no-folder dt_too_large_out -- $<TARGET_FILE:settle> ${GB_IN}/dt_too_large.prm)
gb_bad_input(missing_stl "does_not_exist\\.stl: cannot open STL file"
             --no-folder missing_stl_out -- $<TARGET_FILE:settle> ${GB_IN}/missing_stl.prm)
gb_bad_input(malformed_stl "malformed\\.stl: line 6: expected 'vertex', found 'vertx'"
             --no-folder malformed_stl_out -- $<TARGET_FILE:settle> ${GB_IN}/malformed_stl.prm)
gb_bad_input(truncated_stl "truncated\\.stl: truncated binary STL: header says 12 triangles, file holds 7"
             --no-folder truncated_stl_out -- $<TARGET_FILE:settle> ${GB_IN}/truncated_stl.prm)
if(GB_BUILD_BENCHMARKS)
  gb_bad_input(data_atom_count "bad_count\\.data.*header declares 3 atoms but the Atoms section holds 2 lines"
               -- $<TARGET_FILE:dem_benchmark> --data ${GB_IN}/bad_count.data)
endif()
