# Curve features, Mohr-Coulomb fits, lab-data lookup (no deal.II, no DEM internals).
file(GLOB ANALYSIS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(analysis ${ANALYSIS_SOURCES})
gb_library_includes(analysis)
target_compile_options(analysis PRIVATE ${GB_WARNINGS})
target_link_libraries(analysis PUBLIC Eigen3::Eigen ZLIB::ZLIB)
