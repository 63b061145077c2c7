# File formats: VTK and CSV writers, STL and LAMMPS data files, run output and progress.
file(GLOB IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
list(REMOVE_ITEM IO_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/parameters.cc)
add_library(io ${IO_SOURCES})
gb_library_includes(io)
target_compile_options(io PRIVATE ${GB_WARNINGS} ${GB_FAST_FLAGS})
target_link_libraries(io PUBLIC dem ZLIB::ZLIB PRIVATE VTK::IOXML VTK::CommonDataModel VTK::CommonCore)

# .prm files: the parameter structs read with deal.II's ParameterHandler (io/parameters.h
# forward-declares it, so only this library sees deal.II).
add_library(io_parameters parameters.cc)
gb_library_includes(io_parameters)
target_compile_options(io_parameters PRIVATE ${GB_WARNINGS})
target_link_libraries(io_parameters PUBLIC io)
gb_use_dealii(io_parameters)
# Resource lookup (io/resources.h): the installed tree first, the source tree as fallback.
set_property(SOURCE resources.cc APPEND PROPERTY COMPILE_DEFINITIONS
             GB_SOURCE_DIR="${PROJECT_SOURCE_DIR}" GB_INSTALL_DATADIR="${GB_INSTALL_DATADIR}")
