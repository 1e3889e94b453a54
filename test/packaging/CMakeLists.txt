# The Debian packages (src/packaging): built from this source tree in a
# Release build of its own (the packagers' build, COMPASSD_WERROR as in this
# build), then checked: file lists, conffiles, Depends (no OpenCV or Java in
# the daemon's), maintainer scripts, the installed config, the Python module
# with the system python3, and lintian with 0 errors. Label "package".
find_program(COMPASSD_LINTIAN lintian)
# A cross build (arm64, armhf) checks its own architecture's packages
# instead: cross_package_test.sh (the Architecture: all packages are the
# native build's), in BUILD-deb beside the cross tree: the same depth, so
# ccache (base_dir relative paths) serves its compilations from the tree's.
if(TARGET compassd AND CMAKE_CROSSCOMPILING)
  set(_launchers "")
  if(CMAKE_CXX_COMPILER_LAUNCHER)
    set(_launchers "-DCMAKE_CXX_COMPILER_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}"
                   "-DCMAKE_C_COMPILER_LAUNCHER=${CMAKE_C_COMPILER_LAUNCHER}")
  endif()
  add_test(NAME debian_packages
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cross_package_test.sh
                   ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}-deb ${COMPASSD_CROSS_ARCH}
                   -DCOMPASSD_SYSROOT=${COMPASSD_SYSROOT}
                   -DCOMPASSD_WERROR=${COMPASSD_WERROR} ${_launchers})
  set_tests_properties(debian_packages PROPERTIES LABELS package TIMEOUT 2400)
elseif(TARGET compassd)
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
