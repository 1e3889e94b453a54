# Common part of the Debian 12 cross toolchain files (arm64.cmake,
# armhf.cmake): set COMPASSD_CROSS_ARCH (Debian architecture) and
# COMPASSD_CROSS_TRIPLET (GNU triplet) and include this file.
#
# Compilers: Debian's cross toolchain (crossbuild-essential-<arch>).
# Libraries and headers: a sysroot of the target's own Debian packages made by
# .ci/cross-sysroot (CMAKE_SYSROOT; cached at
# $COMPASSD_CROSS_CACHE/<arch>/sysroot, default /work/cross-cache). Host
# programs (lcm-gen, javac, python3) are taken from the host, libraries,
# headers and CMake packages only from the sysroot.
#
# Tests: CMAKE_CROSSCOMPILING_EMULATOR runs every test binary (and
# gtest_discover_tests' listing at build time) under QEMU's user-mode
# emulation, qemu-<cpu>-static -L <sysroot>, so the target's dynamic loader
# and libraries are the sysroot's. A test that starts another target binary
# itself needs binfmt_misc to know the architecture (.ci/cross-binfmt) and
# QEMU_LD_PREFIX=<sysroot> in the environment (set by the test command).
#
#   cmake -S . -B build-arm64 -G Ninja \
#         -DCMAKE_TOOLCHAIN_FILE=.ci/toolchains/arm64.cmake
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_C_COMPILER ${COMPASSD_CROSS_TRIPLET}-gcc)
set(CMAKE_CXX_COMPILER ${COMPASSD_CROSS_TRIPLET}-g++)
set(CMAKE_LIBRARY_ARCHITECTURE ${COMPASSD_CROSS_TRIPLET})

if(NOT COMPASSD_SYSROOT)
  if(DEFINED ENV{COMPASSD_CROSS_CACHE})
    set(_compassd_cross_cache $ENV{COMPASSD_CROSS_CACHE})
  else()
    set(_compassd_cross_cache /work/cross-cache)
  endif()
  set(COMPASSD_SYSROOT ${_compassd_cross_cache}/${COMPASSD_CROSS_ARCH}/sysroot)
endif()
set(COMPASSD_SYSROOT ${COMPASSD_SYSROOT} CACHE PATH
    "Sysroot of the target's Debian packages (.ci/cross-sysroot ${COMPASSD_CROSS_ARCH})")
if(NOT EXISTS ${COMPASSD_SYSROOT}/.complete)
  message(FATAL_ERROR "No ${COMPASSD_CROSS_ARCH} sysroot at ${COMPASSD_SYSROOT}: run "
                      "`.ci/cross-sysroot ${COMPASSD_CROSS_ARCH}` as root first "
                      "(or pass -DCOMPASSD_SYSROOT=DIR)")
endif()
set(CMAKE_SYSROOT ${COMPASSD_SYSROOT})
set(CMAKE_FIND_ROOT_PATH ${COMPASSD_SYSROOT})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

# pkg-config reads only the target's .pc files and prefixes their paths with
# the sysroot.
set(ENV{PKG_CONFIG_DIR} "")
set(ENV{PKG_CONFIG_LIBDIR}
    "${COMPASSD_SYSROOT}/usr/lib/${COMPASSD_CROSS_TRIPLET}/pkgconfig:${COMPASSD_SYSROOT}/usr/share/pkgconfig")
set(ENV{PKG_CONFIG_SYSROOT_DIR} ${COMPASSD_SYSROOT})

find_program(COMPASSD_QEMU_USER qemu-${COMPASSD_CROSS_QEMU_CPU}-static)
if(COMPASSD_QEMU_USER)
  set(CMAKE_CROSSCOMPILING_EMULATOR ${COMPASSD_QEMU_USER} -L ${COMPASSD_SYSROOT})
else()
  message(WARNING "qemu-${COMPASSD_CROSS_QEMU_CPU}-static not found (apt-get install "
                  "qemu-user-static): the ${COMPASSD_CROSS_ARCH} build's tests cannot run")
endif()

# lcm-gen runs on the host: the sysroot's liblcm-bin is the target's
# (src/lcm/CMakeLists.txt would find it through lcm.pc's exec_prefix, which
# pkg-config prefixes with the sysroot). Its output does not depend on the
# target; the host's is the same LCM release (both Debian 12).
if(EXISTS /usr/bin/lcm-gen)
  set(COMPASSD_LCM_GEN_PROGRAM /usr/bin/lcm-gen CACHE FILEPATH "lcm-gen (host)")
endif()
