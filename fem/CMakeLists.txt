# Linear elastic FE bodies (deal.II + PETSc); the headers stay deal.II-free.
find_library(GMSH_LIB gmsh REQUIRED)
file(GLOB FEM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(fem STATIC ${FEM_SOURCES})
target_include_directories(fem PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(fem PRIVATE ${GB_WARNINGS})
target_link_libraries(fem PUBLIC dem PRIVATE ${GMSH_LIB})
gb_use_dealii(fem)
