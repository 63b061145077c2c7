add_subdirectory(settle)
if(GB_BUILD_BENCHMARKS)
  add_subdirectory(benchmark)
endif()
