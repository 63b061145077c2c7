# The laboratory apparatus: split box and plate generators, specimen preparation (pour),
# the direct shear procedure, platen compression, measurement spheres.
file(GLOB LAB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
list(REMOVE_ITEM LAB_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/compliant_boundary.cc)
add_library(lab ${LAB_SOURCES})
gb_library_includes(lab)
target_compile_options(lab PRIVATE ${GB_WARNINGS} ${GB_FAST_FLAGS})
target_link_libraries(lab PUBLIC dem io)

# The direct shear box with compliant (deal.II) plates: the apparatus on the coupling layer.
add_library(lab_compliant STATIC compliant_boundary.cc)
gb_library_includes(lab_compliant)
target_compile_options(lab_compliant PRIVATE ${GB_WARNINGS} ${GB_FAST_FLAGS})
target_link_libraries(lab_compliant PUBLIC lab coupling)
