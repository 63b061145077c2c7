# Linear elastic FE bodies (deal.II + PETSc); the headers stay deal.II-free.
find_library(GMSH_LIB gmsh REQUIRED)
file(GLOB FEM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(fem STATIC ${FEM_SOURCES})
gb_library_includes(fem)
target_compile_options(fem PRIVATE ${GB_WARNINGS})
target_link_libraries(fem PUBLIC lab PRIVATE ${GMSH_LIB})
gb_use_dealii(fem)
