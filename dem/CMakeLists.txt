# The DEM engine: particles, materials and contact laws, neighbour search, walls, rigid
# bodies, the time step, the communication seam (dem/domain.h; Open MPI in
# dem/mpi_domain.cc). No deal.II, no file formats, no apparatus (tests/check_rooms.sh).
file(GLOB DEM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(dem ${DEM_SOURCES})
gb_library_includes(dem)
target_compile_options(dem PRIVATE ${GB_WARNINGS} ${GB_FAST_FLAGS})
target_link_libraries(dem PUBLIC ZLIB::ZLIB MPI::MPI_CXX)
# sqrt without errno and no floating-point traps assumed, so that the contact-law loops over
# a batch of contacts vectorise with AVX2 as with AVX-512 (the engine never reads errno nor
# enables traps; results are unchanged).
target_compile_options(dem PRIVATE -fno-math-errno -fno-trapping-math)
