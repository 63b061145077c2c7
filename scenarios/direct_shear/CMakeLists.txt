add_executable(direct_shear direct_shear.cc)
target_compile_options(direct_shear PRIVATE ${GB_WARNINGS})
target_link_libraries(direct_shear PRIVATE dem dem_parameters analysis coupling)
target_compile_definitions(direct_shear PRIVATE GB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
