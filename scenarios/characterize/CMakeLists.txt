add_executable(characterize characterize.cc)
target_compile_options(characterize PRIVATE ${GB_WARNINGS})
target_link_libraries(characterize PRIVATE dem dem_parameters analysis)
target_compile_definitions(characterize PRIVATE GB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
