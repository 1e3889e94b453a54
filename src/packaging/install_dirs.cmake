# compassd — where `cmake --install` and the Debian packages put the files
# that are not plain programs (included by the top-level CMakeLists.txt
# before src/, whose install() rules use these variables).
#
# With CMAKE_INSTALL_PREFIX=/usr (a distribution's build, the packages) the
# systemd unit, sysusers.d and udev directories are the distribution's own,
# read from systemd.pc / udev.pc (Debian 12: /lib/systemd/system,
# /usr/lib/sysusers.d, /lib/udev/rules.d; later releases: all under /usr),
# and the Python types go to /usr/lib/python3/dist-packages, which Debian's
# python3 searches. With any other prefix (a local /usr/local install, a
# staging directory) everything stays under the prefix as before. Each is a
# cache variable, so a cross build against a sysroot, or a packager, can set
# it explicitly (-DCOMPASSD_SYSTEMD_UNIT_DIR=/usr/lib/systemd/system).

if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  pkg_get_variable(_compassd_pc_unit_dir systemd systemdsystemunitdir)
  pkg_get_variable(_compassd_pc_sysusers_dir systemd sysusersdir)
  pkg_get_variable(_compassd_pc_udev_dir udev udevdir)
  if(NOT _compassd_pc_unit_dir)
    set(_compassd_pc_unit_dir /lib/systemd/system)       # Debian 12's
  endif()
  if(NOT _compassd_pc_sysusers_dir)
    set(_compassd_pc_sysusers_dir /usr/lib/sysusers.d)
  endif()
  if(_compassd_pc_udev_dir)
    set(_compassd_pc_udev_dir ${_compassd_pc_udev_dir}/rules.d)
  else()
    set(_compassd_pc_udev_dir /lib/udev/rules.d)
  endif()
  set(_compassd_python_dir lib/python3/dist-packages)
else()
  set(_compassd_pc_unit_dir lib/systemd/system)
  set(_compassd_pc_sysusers_dir lib/sysusers.d)
  set(_compassd_pc_udev_dir lib/udev/rules.d)
  set(_compassd_python_dir ${CMAKE_INSTALL_DATADIR}/compassd/python)
endif()
set(COMPASSD_SYSTEMD_UNIT_DIR ${_compassd_pc_unit_dir} CACHE STRING
    "Install directory of compassd.service")
set(COMPASSD_SYSUSERS_DIR ${_compassd_pc_sysusers_dir} CACHE STRING
    "Install directory of the sysusers.d file (compassd.conf)")
set(COMPASSD_UDEV_RULES_DIR ${_compassd_pc_udev_dir} CACHE STRING
    "Install directory of 60-compassd.rules")
set(COMPASSD_PYTHON_DIR ${_compassd_python_dir} CACHE STRING
    "Install directory of the Python package 'compassd' (the LCM types)")
