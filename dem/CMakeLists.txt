# Granular core: no deal.II in these headers (parameters.h forward-declares ParameterHandler).
add_library(dem
  particles.cc
  material.cc
  triangle_mesh.cc
  stl_reader.cc
  neighbor_list.cc
  walls.cc
  simulation.cc
  vtk_writer.cc
  csv_writer.cc
  data_file.cc
  time_step.cc
  pour.cc
)
target_include_directories(dem PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(dem PRIVATE ${GB_WARNINGS} ${GB_FAST_FLAGS})
target_link_libraries(dem PUBLIC ZLIB::ZLIB)

# Parameter structs of the DEM core, read with deal.II's ParameterHandler.
add_library(dem_parameters parameters.cc)
target_include_directories(dem_parameters PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(dem_parameters PRIVATE ${GB_WARNINGS})
target_link_libraries(dem_parameters PUBLIC dem)
gb_use_dealii(dem_parameters)

# Run output (VTK series, CSV, progress); uses the parameter structs but not deal.II itself.
target_sources(dem PRIVATE output.cc)
