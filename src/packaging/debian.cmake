# compassd — Debian packages from this tree with CPack's DEB generator.
#
#   cmake -S . -B build-deb -G Ninja -DCMAKE_BUILD_TYPE=Release \
#         -DCMAKE_INSTALL_PREFIX=/usr -DCOMPASSD_BUILD_TESTS=OFF \
#         "-DCMAKE_EXE_LINKER_FLAGS=-Wl,-z,relro -Wl,-z,now"
#   cmake --build build-deb --target package      # → build-deb/*.deb
#
# (test/packaging/package_test.sh, `ctest -L package`, does exactly this in
# BUILD/deb and checks the packages: file lists, Depends, scripts, lintian.)
# One package per CMake install component (the COMPONENT of every install()
# rule):
#   compassd                 daemon     compassd, compassctl, the unit, sysusers.d,
#                                       udev rule, /etc/compassd/compassd.toml
#                                       (conffile), compassd(8) compassctl(1)
#                                       compassd.toml(5)
#   compassd-tools           tools      compass-replay, compass-sim, compass-bench
#                                       (OpenCV), compass-spy (Java)
#   compassd-lcmtypes-dev    dev        C++ headers of the LCM types, the .lcm files
#   python3-compassd         python     the Python module `compassd` (LCM types)
#   libcompassd-lcmtypes-java java      compassd-lcmtypes.jar
# Depends: of the binaries from dpkg-shlibdeps (CPACK_DEBIAN_PACKAGE_SHLIBDEPS),
# plus what scripts and data need by hand (below). Maintainer scripts:
# src/packaging/compassd.{postinst,prerm,postrm} (debhelper's conventions).
# Every package gets /usr/share/doc/<package>/{copyright,changelog.Debian.gz}
# and gzip'ed man pages; those files are EXCLUDE_FROM_ALL install rules, so
# a plain `cmake --install` puts only the uncompressed man pages (component
# "man", not packaged) under the prefix.
#
# Cross builds (arm64, armhf) use the same rules: the architecture is the
# target's (COMPASSD_DEB_ARCHITECTURE, from the cross compiler's triplet by
# dpkg-architecture), and dpkg-shlibdeps resolves the target's libraries
# either through Debian's multiarch (dpkg --add-architecture arm64; apt-get
# install liblcm-dev:arm64 ...: DEB_HOST_ARCH is exported to cpack for that)
# or in a sysroot (COMPASSD_DEB_SHLIBDEPS_SYSROOT: its library directories
# are passed to dpkg-shlibdeps with -l, its dpkg database with
# DPKG_ADMINDIR). test/packaging/cross_package_test.sh builds and checks the
# arm64 and armhf packages this way (.ci/cross-test).
#
# Architectures and boards (`dpkg --print-architecture` on the device says
# which package to take):
#   arm64  ARMv8-A, 64-bit userland: Raspberry Pi 3, 3+, 4, 400, 5, Zero 2 W
#          and the Compute Modules 3/3+/4/5 with the 64-bit Raspberry Pi OS
#          (bookworm) or Debian 12 arm64; other ARMv8 boards on Debian 12.
#   armhf  Debian's armhf baseline: ARMv7-A, VFPv3-D16, Thumb-2 (no NEON
#          assumed), 32-bit userland: Raspberry Pi 2 and everything after it
#          (3, 4, 5, Zero 2 W) with the 32-bit Raspberry Pi OS (bookworm) or
#          Debian 12 armhf. Raspberry Pi OS's 32-bit userland (Raspbian) has
#          the same architecture name and ABI, built for ARMv6, so the
#          package's Depends resolve there and its ARMv7 code runs on these
#          boards' ARMv7/ARMv8 cores.
#   ARMv6  Raspberry Pi 1 (A, A+, B, B+), Zero, Zero W, Compute Module 1
#          (ARM1176JZF-S) cannot run Debian's armhf code (Illegal instruction:
#          it uses ARMv7 and Thumb-2 instructions), and no Debian port fits
#          (armel is soft-float, Raspberry Pi OS's libraries are hard-float).
#          Build on the device under the 32-bit Raspberry Pi OS (bookworm),
#          whose gcc targets ARMv6 + VFPv2 hard-float by default, with the
#          same command as any Debian system (README, "Installing on a
#          device"; COMPASSD_BUILD_TESTS=OFF, -j1 and swap on 512 MB): its
#          packages then depend on Raspbian's libraries. A cross build with
#          Debian's arm-linux-gnueabihf-gcc and -march=armv6 is not enough:
#          Debian's armhf libstdc++, libgcc and crt files in the sysroot are
#          ARMv7 code; it needs a sysroot of Raspberry Pi OS's own packages.
#          Neither way is tested here (Raspberry Pi OS's archive is not
#          reachable from CI).

if(NOT CMAKE_HOST_SYSTEM_NAME STREQUAL "Linux")
  return()
endif()
find_program(COMPASSD_DPKG dpkg)
find_program(COMPASSD_DPKG_ARCHITECTURE dpkg-architecture)
find_program(COMPASSD_GZIP gzip)
if(NOT COMPASSD_DPKG OR NOT COMPASSD_GZIP)
  message(STATUS "compassd packaging: no dpkg or gzip: the Debian packages are not configured")
  return()
endif()

# ---- the architecture -------------------------------------------------------
set(_compassd_deb_arch "")
if(CMAKE_CROSSCOMPILING AND COMPASSD_DPKG_ARCHITECTURE)
  set(_compassd_triplet "${CMAKE_LIBRARY_ARCHITECTURE}")
  if(NOT _compassd_triplet)
    execute_process(COMMAND ${CMAKE_C_COMPILER} -dumpmachine
                    OUTPUT_VARIABLE _compassd_triplet OUTPUT_STRIP_TRAILING_WHITESPACE
                    ERROR_QUIET)
  endif()
  execute_process(COMMAND ${COMPASSD_DPKG_ARCHITECTURE} -t ${_compassd_triplet} -qDEB_HOST_ARCH
                  OUTPUT_VARIABLE _compassd_deb_arch OUTPUT_STRIP_TRAILING_WHITESPACE
                  ERROR_QUIET)
elseif(NOT CMAKE_CROSSCOMPILING)
  execute_process(COMMAND ${COMPASSD_DPKG} --print-architecture
                  OUTPUT_VARIABLE _compassd_deb_arch OUTPUT_STRIP_TRAILING_WHITESPACE)
endif()
set(COMPASSD_DEB_ARCHITECTURE "${_compassd_deb_arch}" CACHE STRING
    "Debian architecture of the compassd and compassd-tools packages (amd64, arm64, armhf...)")
if(NOT COMPASSD_DEB_ARCHITECTURE)
  message(WARNING "compassd packaging: cannot tell the Debian architecture of this (cross) "
                  "build; set -DCOMPASSD_DEB_ARCHITECTURE=arm64 (or armhf...)")
endif()
set(_compassd_default_sysroot "")
if(CMAKE_CROSSCOMPILING AND CMAKE_SYSROOT)
  set(_compassd_default_sysroot ${CMAKE_SYSROOT})
endif()
set(COMPASSD_DEB_SHLIBDEPS_SYSROOT "${_compassd_default_sysroot}" CACHE PATH
    "Cross builds without multiarch: the target's root file system, for dpkg-shlibdeps")
set(COMPASSD_DEB_MAINTAINER "compassd maintainers <maintainers@compassd.invalid>" CACHE STRING
    "Maintainer field of the Debian packages")
set(COMPASSD_DEB_RELEASE 1 CACHE STRING "Debian revision of the packages (VERSION-REVISION)")

# ---- docs of every package: copyright, changelog, gzip'ed man pages --------
set(COMPASSD_DEB_PACKAGES
    "daemon:compassd" "tools:compassd-tools" "dev:compassd-lcmtypes-dev"
    "python:python3-compassd" "java:libcompassd-lcmtypes-java")
string(TIMESTAMP _compassd_changelog_date "%a, %d %b %Y %H:%M:%S +0000" UTC)
set(_compassd_doc_dir ${PROJECT_BINARY_DIR}/packaging/doc)
set(_compassd_doc_outputs "")
foreach(_pair ${COMPASSD_DEB_PACKAGES})
  string(REPLACE ":" ";" _pair "${_pair}")
  list(GET _pair 0 _component)
  list(GET _pair 1 _package)
  set(COMPASSD_DEB_PACKAGE ${_package})
  set(COMPASSD_DEB_VERSION ${PROJECT_VERSION}-${COMPASSD_DEB_RELEASE})
  set(COMPASSD_DEB_DATE ${_compassd_changelog_date})
  configure_file(${CMAKE_CURRENT_LIST_DIR}/changelog.in
                 ${_compassd_doc_dir}/${_package}/changelog.Debian @ONLY)
  add_custom_command(
    OUTPUT ${_compassd_doc_dir}/${_package}/changelog.Debian.gz
    COMMAND ${COMPASSD_GZIP} -9nkf ${_compassd_doc_dir}/${_package}/changelog.Debian
    DEPENDS ${_compassd_doc_dir}/${_package}/changelog.Debian
    VERBATIM)
  list(APPEND _compassd_doc_outputs ${_compassd_doc_dir}/${_package}/changelog.Debian.gz)
  install(FILES ${CMAKE_CURRENT_LIST_DIR}/copyright
                ${_compassd_doc_dir}/${_package}/changelog.Debian.gz
          DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/${_package}
          COMPONENT ${_component} EXCLUDE_FROM_ALL)
endforeach()
add_custom_target(compassd_debian_docs ALL DEPENDS ${_compassd_doc_outputs})

# ---- CPack --------------------------------------------------------------------
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME compassd)
set(CPACK_PACKAGE_VENDOR "compassd")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
# Empty: each package's summary is the first line of its DESCRIPTION below
# (CPack would put this one line in front of every description).
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "")
set(CPACK_PACKAGING_INSTALL_PREFIX ${CMAKE_INSTALL_PREFIX})
set(CPACK_STRIP_FILES ON)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL daemon tools dev python java)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_RELEASE ${COMPASSD_DEB_RELEASE})
set(CPACK_DEBIAN_PACKAGE_MAINTAINER "${COMPASSD_DEB_MAINTAINER}")
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS OFF)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE ${COMPASSD_DEB_ARCHITECTURE})
set(CPACK_DEBIAN_COMPRESSION_TYPE xz)

set(_compassd_long_daemon
    "compassd reads a magnetometer and an accelerometer (Linux IIO drivers, or\nchips on a raw I2C bus), removes the device's own magnetic offset (hard\niron) by recursive least squares while the device is in ordinary use, and\npublishes a tilt-compensated heading over LCM. It runs as a sandboxed\nsystemd service (DynamicUser) and keeps its calibration across reboots in\n/var/lib/compassd.\n\nThis package has the daemon, compassctl (status, commands), the systemd\nunit, the sensor groups (sysusers.d) and their udev rule. The installed\nconfiguration selects the first IIO sensors the kernel offers.")
set(CPACK_DEBIAN_DAEMON_PACKAGE_NAME compassd)
set(CPACK_DEBIAN_DAEMON_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_DAEMON_DESCRIPTION
    "compass daemon: hard-iron calibration, heading over LCM\n${_compassd_long_daemon}")
# systemd-sysusers (postinst), deb-systemd-helper and -invoke (postinst,
# prerm, postrm: init-system-helpers); udevadm is called only if present.
set(CPACK_DEBIAN_DAEMON_PACKAGE_DEPENDS "systemd, init-system-helpers (>= 1.52)")
set(CPACK_DEBIAN_DAEMON_PACKAGE_SUGGESTS "compassd-tools")
set(CPACK_DEBIAN_DAEMON_PACKAGE_CONTROL_EXTRA
    ${CMAKE_CURRENT_LIST_DIR}/compassd/conffiles
    ${CMAKE_CURRENT_LIST_DIR}/compassd/postinst
    ${CMAKE_CURRENT_LIST_DIR}/compassd/prerm
    ${CMAKE_CURRENT_LIST_DIR}/compassd/postrm)

set(CPACK_DEBIAN_TOOLS_PACKAGE_NAME compassd-tools)
set(CPACK_DEBIAN_TOOLS_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_TOOLS_DESCRIPTION
    "compass daemon: replay, simulation, benchmark and LCM spy tools\ncompass-replay runs compassd's calibrator over a CSV recording,\ncompass-sim writes recordings of a simulated hand-held device,\ncompass-bench reproduces the calibration benchmarks (with plots, OpenCV),\nand compass-spy opens lcm-spy with compassd's LCM types (Java).")
# compass-spy (a shell script): java, lcm.jar, jchart2d.jar and our jar.
set(CPACK_DEBIAN_TOOLS_PACKAGE_DEPENDS
    "default-jre-headless | java8-runtime-headless, liblcm-java, libjchart2d-java, libcompassd-lcmtypes-java (= ${PROJECT_VERSION}-${COMPASSD_DEB_RELEASE})")
set(CPACK_DEBIAN_TOOLS_PACKAGE_RECOMMENDS "compassd")

set(CPACK_DEBIAN_DEV_PACKAGE_NAME compassd-lcmtypes-dev)
set(CPACK_DEBIAN_DEV_PACKAGE_SECTION libdevel)
set(CPACK_DEBIAN_DEV_PACKAGE_ARCHITECTURE all)
set(CPACK_DEBIAN_DEV_PACKAGE_DEPENDS "liblcm-dev")
set(CPACK_DEBIAN_DEV_DESCRIPTION
    "compass daemon: LCM message types for C++\nThe C++ headers (lcm-gen) of the messages compassd publishes and listens\nto (heading_t, calibration_t, status_t, raw_t, command_t in the LCM\npackage compassd), and their .lcm sources for other languages' lcm-gen.")

set(CPACK_DEBIAN_PYTHON_PACKAGE_NAME python3-compassd)
set(CPACK_DEBIAN_PYTHON_PACKAGE_SECTION python)
set(CPACK_DEBIAN_PYTHON_PACKAGE_ARCHITECTURE all)
set(CPACK_DEBIAN_PYTHON_PACKAGE_DEPENDS "python3:any")
set(CPACK_DEBIAN_PYTHON_DESCRIPTION
    "compass daemon: LCM message types for Python 3\nThe module compassd (lcm-gen) decodes and encodes the messages compassd\npublishes and listens to. Receiving them needs the LCM Python module\nlcm, which Debian 12 does not package: pip install lcm (in a virtual\nenvironment made with --system-site-packages).")

set(CPACK_DEBIAN_JAVA_PACKAGE_NAME libcompassd-lcmtypes-java)
set(CPACK_DEBIAN_JAVA_PACKAGE_SECTION java)
set(CPACK_DEBIAN_JAVA_PACKAGE_ARCHITECTURE all)
set(CPACK_DEBIAN_JAVA_PACKAGE_DEPENDS "liblcm-java")
set(CPACK_DEBIAN_JAVA_DESCRIPTION
    "compass daemon: LCM message types for Java\ncompassd-lcmtypes.jar (lcm-gen) has the classes of the messages compassd\npublishes and listens to, for Java clients and lcm-spy.")

# Cross builds: the target's libraries for dpkg-shlibdeps (see the header).
set(CPACK_PROJECT_CONFIG_FILE ${PROJECT_BINARY_DIR}/packaging/cpack_project_config.cmake)
set(COMPASSD_DEB_HOST_ARCH_FOR_CPACK "")
if(CMAKE_CROSSCOMPILING)
  set(COMPASSD_DEB_HOST_ARCH_FOR_CPACK ${COMPASSD_DEB_ARCHITECTURE})
endif()
configure_file(${CMAKE_CURRENT_LIST_DIR}/cpack_project_config.cmake.in
               ${CPACK_PROJECT_CONFIG_FILE} @ONLY)
if(COMPASSD_DEB_SHLIBDEPS_SYSROOT)
  set(_compassd_sysroot_bin ${PROJECT_BINARY_DIR}/packaging/sysroot-bin)
  file(MAKE_DIRECTORY ${_compassd_sysroot_bin})
  file(CREATE_LINK ${CMAKE_CURRENT_LIST_DIR}/dpkg-query-sysroot ${_compassd_sysroot_bin}/dpkg-query
       SYMBOLIC)
  file(WRITE ${_compassd_sysroot_bin}/dpkg-shlibdeps
       "#!/bin/sh\nexec /usr/bin/dpkg-shlibdeps --admindir=\"${COMPASSD_DEB_SHLIBDEPS_SYSROOT}/var/lib/dpkg\" \"$@\"\n")
  file(CHMOD ${_compassd_sysroot_bin}/dpkg-shlibdeps PERMISSIONS OWNER_READ OWNER_WRITE
       OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
endif()

include(CPack)
