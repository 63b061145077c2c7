add_executable(characterize characterize.cc)
target_compile_options(characterize PRIVATE ${GB_WARNINGS})
target_link_libraries(characterize PRIVATE lab io_parameters analysis)
