add_executable(diagnose diagnose.cc diagnose_app.cc diagnose_report.cc)
target_compile_options(diagnose PRIVATE ${GB_WARNINGS})
target_link_libraries(diagnose PRIVATE analysis io_parameters)
# It runs the direct_shear beside it (io/resources.h: sibling_executable).
add_dependencies(diagnose direct_shear)
