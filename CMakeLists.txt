cmake_minimum_required(VERSION 3.22)
project(mondi LANGUAGES CXX VERSION 0.1.0)

# Monitored Distillation on the CPU: kernels -> engine -> model -> train -> tools.
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(MONDI_NATIVE "Compile for the build machine's CPU (-march=native)" ON)
option(MONDI_BUILD_BENCH "Build the Google Benchmark programs in bench/" ON)
option(MONDI_BUILD_TESTS "Build the doctest suite in tests/" ON)
option(MONDI_MPI "Build with MPI (Open MPI) so train, teachers and eval can run on several processes" ON)
option(MONDI_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer (the CI sanitizer job)" OFF)

# No -ffast-math / -Ofast anywhere: results must be reproducible and IEEE-exact.
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O2 -g -DNDEBUG")
add_compile_options(-Wall -Wextra -Wno-unused-parameter -ffp-contract=off)
if(MONDI_NATIVE)
  add_compile_options(-march=native)
endif()
if(MONDI_SANITIZE)
  # Any undefined behaviour aborts the test that hit it instead of printing and carrying on.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
# xsimd is header-only; Debian's xsimdTargets.cmake wants libxtl for its optional xtl support, which
# we do not use, so take the headers directly.
find_path(XSIMD_INCLUDE_DIR xsimd/xsimd.hpp REQUIRED)
add_library(mondi_xsimd INTERFACE)
target_include_directories(mondi_xsimd SYSTEM INTERFACE ${XSIMD_INCLUDE_DIR})
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(PkgConfig REQUIRED)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)
find_package(Threads REQUIRED)

# One static library per layer; sources are every .cpp in the layer's folder.
function(mondi_layer name dir)
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.cpp)
  if(srcs)
    add_library(${name} STATIC ${srcs})
    target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(${name} PUBLIC ${ARGN})
  else()  # a layer with headers only (so far)
    add_library(${name} INTERFACE)
    target_include_directories(${name} INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(${name} INTERFACE ${ARGN})
  endif()
endfunction()

mondi_layer(mondi_kernels kernels mondi_xsimd OpenMP::OpenMP_CXX Eigen3::Eigen)
# Eigen serves small dense algebra outside the hot kernels; it must not start OpenMP work of its own
# (the project's parallel loops split work by shape so results never depend on the thread count).
target_compile_definitions(mondi_kernels PUBLIC EIGEN_DONT_PARALLELIZE)
mondi_layer(mondi_engine engine mondi_kernels PkgConfig::STB Threads::Threads)
# MPI is optional: without it (or with -DMONDI_MPI=OFF) every run is a single process.
if(MONDI_MPI)
  enable_language(C)  # FindMPI probes the C compiler wrapper
  find_package(MPI COMPONENTS C)
endif()
if(MONDI_MPI AND MPI_C_FOUND)
  target_link_libraries(mondi_engine PUBLIC MPI::MPI_C)
  target_compile_definitions(mondi_engine PRIVATE MONDI_WITH_MPI=1)
  message(STATUS "mondi: MPI ${MPI_C_VERSION} (${MPIEXEC_EXECUTABLE})")
else()
  message(STATUS "mondi: no MPI; runs are single-process")
endif()
mondi_layer(mondi_model model mondi_engine)
mondi_layer(mondi_train train mondi_model)

file(GLOB tool_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tools/*.cpp)
if(tool_srcs)
  add_executable(mondi ${tool_srcs})
  target_link_libraries(mondi PRIVATE mondi_train)
endif()

if(MONDI_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MONDI_BUILD_BENCH)
  add_subdirectory(bench)
endif()
