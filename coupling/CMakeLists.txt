# Coupling of the DEM walls to the FE boundary bodies (deal.II-free sources: the deal.II code
# stays in fem/).
add_library(coupling STATIC plate_coupling.cc)
gb_library_includes(coupling)
target_compile_options(coupling PRIVATE ${GB_WARNINGS} ${GB_FAST_FLAGS})
target_link_libraries(coupling PUBLIC dem fem)
