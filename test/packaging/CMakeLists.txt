# The Debian packages (src/packaging): built from this source tree in a
# Release build of its own (the packagers' build, COMPASSD_WERROR as in this
# build), then checked: file lists, conffiles, Depends (no OpenCV or Java in
# the daemon's), maintainer scripts, the installed config, the Python module
# with the system python3, and lintian with 0 errors. Label "package".
find_program(COMPASSD_LINTIAN lintian)
if(TARGET compassd)
  set(_launchers "")
  if(CMAKE_CXX_COMPILER_LAUNCHER)
    set(_launchers "-DCMAKE_CXX_COMPILER_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}"
                   "-DCMAKE_C_COMPILER_LAUNCHER=${CMAKE_C_COMPILER_LAUNCHER}")
  endif()
  add_test(NAME debian_packages
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/package_test.sh
                   ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/deb
                   -DCOMPASSD_WERROR=${COMPASSD_WERROR} ${_launchers})
  set_tests_properties(debian_packages PROPERTIES LABELS package TIMEOUT 2400)
endif()
