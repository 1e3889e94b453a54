# Tests mirror src/: one directory per module, one *_test.cc per piece.
# Labels: (none) = unit, "integration" = starts the real daemon,
# "kernel" = boots a Linux kernel under QEMU (ctest -L kernel).
find_package(GTest REQUIRED)
include(GoogleTest)

# The counting global allocator of the no-allocation tests
# (counting_allocator.h): link it into a test binary to replace operator new.
add_library(compassd_counting_allocator OBJECT counting_allocator.cc)
target_include_directories(compassd_counting_allocator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# compassd_add_test(NAME SOURCES a.cc b.cc LIBS lib1 lib2 [LABELS l])
function(compassd_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    COMPASSD_SHARED_DIR="${CMAKE_SOURCE_DIR}/../shared"
    COMPASSD_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${ARG_LABELS}")
endfunction()

# Cross-module suites (integration, kernel, bench) are built whenever the
# daemon module is.
set(_areas ${COMPASSD_MODULES})
if("daemon" IN_LIST COMPASSD_MODULES)
  list(APPEND _areas integration kernel systemd)
endif()
if(COMPASSD_BUILD_BENCHMARKS)
  list(APPEND _areas bench)
endif()
# The man pages and the Debian packages (src/man, src/packaging).
list(APPEND _areas man packaging)
foreach(area ${_areas})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
