# Every tests/test_<name>.cpp is its own doctest executable and its own CTest entry, so one broken
# area never hides the others. MONDI_SOURCE_DIR and MONDI_SHARED_DIR let tests find fixtures and
# ../shared/data without depending on the working directory.
find_package(doctest REQUIRED)
add_library(mondi_doctest_main OBJECT doctest_main.cpp)
target_link_libraries(mondi_doctest_main PUBLIC doctest::doctest)

get_filename_component(MONDI_SHARED_DIR_DEFAULT ${PROJECT_SOURCE_DIR}/../shared ABSOLUTE)
set(MONDI_SHARED_DIR ${MONDI_SHARED_DIR_DEFAULT} CACHE PATH "Folder holding data/ with real RGB-D samples")

file(GLOB test_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${test_srcs})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src} $<TARGET_OBJECTS:mondi_doctest_main>)
  target_link_libraries(${name} PRIVATE mondi_train doctest::doctest)
  target_compile_definitions(${name} PRIVATE
    MONDI_SOURCE_DIR="${PROJECT_SOURCE_DIR}" MONDI_SHARED_DIR="${MONDI_SHARED_DIR}")
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=2" TIMEOUT 900)
endforeach()

# These drive the built `mondi` binary the way a user does (tests/cli_fixture.h).
foreach(name test_cli test_robustness)
  if(TARGET mondi AND TARGET ${name})
    add_dependencies(${name} mondi)
    target_compile_definitions(${name} PRIVATE MONDI_BIN="$<TARGET_FILE:mondi>")
  endif()
endforeach()
