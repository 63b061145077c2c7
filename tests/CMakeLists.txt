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
