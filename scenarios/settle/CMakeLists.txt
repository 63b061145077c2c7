add_executable(settle settle.cc)
target_compile_options(settle PRIVATE ${GB_WARNINGS})
target_link_libraries(settle PRIVATE lab io_parameters)
