add_executable(direct_shear direct_shear.cc direct_shear_parameters.cc)
target_compile_options(direct_shear PRIVATE ${GB_WARNINGS})
target_link_libraries(direct_shear PRIVATE lab_compliant io_parameters analysis)
