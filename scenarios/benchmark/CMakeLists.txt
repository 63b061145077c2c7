# Throughput benchmark on the shared 29,298-sphere packing (no deal.II: keeps its memory
# footprint that of the DEM core).
add_executable(dem_benchmark throughput.cc)
target_compile_options(dem_benchmark PRIVATE ${GB_WARNINGS} ${GB_FAST_FLAGS})
target_link_libraries(dem_benchmark PRIVATE dem io MPI::MPI_CXX)

# Output cost of one VTK frame (particles and contact network) of the confined case.
add_executable(vtk_frame_benchmark vtk_frame.cc)
target_compile_options(vtk_frame_benchmark PRIVATE ${GB_WARNINGS} ${GB_FAST_FLAGS})
target_link_libraries(vtk_frame_benchmark PRIVATE dem io)
