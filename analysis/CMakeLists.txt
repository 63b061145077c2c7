# Curve features, Mohr-Coulomb fits, lab-data lookup (no deal.II, no DEM internals).
file(GLOB ANALYSIS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(analysis ${ANALYSIS_SOURCES})
target_include_directories(analysis PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(analysis PRIVATE ${GB_WARNINGS})
target_link_libraries(analysis PUBLIC Eigen3::Eigen)
