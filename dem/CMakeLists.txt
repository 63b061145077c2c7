# Granular core: no deal.II in these headers (parameters.h forward-declares ParameterHandler).
file(GLOB DEM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
list(REMOVE_ITEM DEM_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/parameters.cc)
add_library(dem ${DEM_SOURCES})
target_include_directories(dem PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(dem PRIVATE ${GB_WARNINGS} ${GB_FAST_FLAGS})
target_link_libraries(dem PUBLIC ZLIB::ZLIB)

# Parameter structs of the DEM core, read with deal.II's ParameterHandler.
add_library(dem_parameters parameters.cc)
target_include_directories(dem_parameters PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(dem_parameters PRIVATE ${GB_WARNINGS})
target_link_libraries(dem_parameters PUBLIC dem)
gb_use_dealii(dem_parameters)
