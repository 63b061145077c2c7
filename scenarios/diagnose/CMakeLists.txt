add_executable(diagnose diagnose.cc)
target_compile_options(diagnose PRIVATE ${GB_WARNINGS})
target_link_libraries(diagnose PRIVATE analysis io_parameters)
target_compile_definitions(diagnose PRIVATE GB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                            GB_DIRECT_SHEAR_EXE="$<TARGET_FILE:direct_shear>")
add_dependencies(diagnose direct_shear)
