# Cross build for Debian armhf (arm-linux-gnueabihf): Debian's baseline is
# ARMv7-A with VFPv3-D16 hardware floating point and Thumb-2 (no NEON
# assumed), i.e. 32-bit Debian / Raspberry Pi OS on Raspberry Pi 2 and later
# and other ARMv7 boards. Not ARMv6 (Pi 1, Pi Zero / Zero W): see README.
# See debian-cross.cmake.
#   .ci/cross-sysroot armhf && cmake -S . -B build-armhf -G Ninja \
#       -DCMAKE_TOOLCHAIN_FILE=.ci/toolchains/armhf.cmake
set(CMAKE_SYSTEM_PROCESSOR armv7l)
set(COMPASSD_CROSS_ARCH armhf)
set(COMPASSD_CROSS_TRIPLET arm-linux-gnueabihf)
set(COMPASSD_CROSS_QEMU_CPU arm)
# GCC notes that the ABI of some std::vector iterators changed in GCC 7.1
# (-Wpsabi) on every armhf file that passes one; nothing of ours crosses
# that boundary to GCC < 7 code.
set(CMAKE_CXX_FLAGS_INIT -Wno-psabi)
include(${CMAKE_CURRENT_LIST_DIR}/debian-cross.cmake)
