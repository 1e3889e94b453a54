# Cross build for Debian arm64 (aarch64-linux-gnu, ARMv8-A): 64-bit
# Raspberry Pi OS / Debian on Raspberry Pi 3, 4, 5, Zero 2 W and other
# ARMv8 boards. See debian-cross.cmake.
#   .ci/cross-sysroot arm64 && cmake -S . -B build-arm64 -G Ninja \
#       -DCMAKE_TOOLCHAIN_FILE=.ci/toolchains/arm64.cmake
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(COMPASSD_CROSS_ARCH arm64)
set(COMPASSD_CROSS_TRIPLET aarch64-linux-gnu)
set(COMPASSD_CROSS_QEMU_CPU aarch64)
include(${CMAKE_CURRENT_LIST_DIR}/debian-cross.cmake)
