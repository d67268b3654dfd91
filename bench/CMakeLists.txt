# Every bench/bench_<name>.cpp is a Google Benchmark program.
find_package(benchmark REQUIRED)
file(GLOB bench_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${bench_srcs})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE mondi_train benchmark::benchmark)
endforeach()

# Whole-program timings (no Google Benchmark): bench/time_<name>.cpp.
file(GLOB time_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/time_*.cpp)
foreach(src ${time_srcs})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE mondi_train)
  if(MONDI_MPI AND MPI_C_FOUND)
    target_compile_definitions(${name} PRIVATE MONDI_WITH_MPI=1)
  endif()
endforeach()
