# compassd_lcm: the LCM message types (types/*.lcm, package "compassd"),
# generated at build time by lcm-gen for C++, Python and (with a JDK) Java;
# record → message conversion; the publisher; the command-channel listener.
# Executables: compassctl (C++), compass-spy (lcm-spy with our types).
#
# LCM is found either as a CMake package (LCM ≥ 1.4 installs lcmConfig.cmake
# with the targets lcm::lcm and lcm::lcm-gen) or, on Debian 12 (LCM 1.3.1:
# liblcm-dev ships only lcm.pc, liblcm-bin /usr/bin/lcm-gen), through
# pkg-config. lcm-gen is taken from the same installation as the library so
# the generated code matches it (a `pip install lcm` puts its own, newer
# lcm-gen first on PATH).

# ---- the LCM library and lcm-gen -------------------------------------------
find_package(lcm CONFIG QUIET)
if(lcm_FOUND AND TARGET lcm::lcm)
  set(_compassd_lcm_library lcm::lcm)
  if(TARGET lcm::lcm-gen)
    set(COMPASSD_LCM_GEN $<TARGET_FILE:lcm::lcm-gen>)
    set(_compassd_lcm_gen_dep lcm::lcm-gen)
  endif()
  get_filename_component(_compassd_lcm_prefix "${lcm_DIR}/../../.." ABSOLUTE)
  message(STATUS "compassd_lcm: LCM ${lcm_VERSION} (CMake package, ${lcm_DIR})")
else()
  pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
  set(_compassd_lcm_library PkgConfig::LCM)
  pkg_get_variable(_compassd_lcm_prefix lcm exec_prefix)
  message(STATUS "compassd_lcm: LCM ${LCM_VERSION} (pkg-config)")
endif()
if(NOT COMPASSD_LCM_GEN)
  find_program(COMPASSD_LCM_GEN_PROGRAM lcm-gen
               HINTS "${_compassd_lcm_prefix}/bin" NO_DEFAULT_PATH)
  if(NOT COMPASSD_LCM_GEN_PROGRAM)
    find_program(COMPASSD_LCM_GEN_PROGRAM lcm-gen)
  endif()
  if(NOT COMPASSD_LCM_GEN_PROGRAM)
    message(FATAL_ERROR
      "compassd_lcm: lcm-gen not found (looked in ${_compassd_lcm_prefix}/bin "
      "and PATH). On Debian: apt-get install liblcm-bin.")
  endif()
  set(COMPASSD_LCM_GEN ${COMPASSD_LCM_GEN_PROGRAM})
endif()
message(STATUS "compassd_lcm: lcm-gen: ${COMPASSD_LCM_GEN}")

# ---- generated code ---------------------------------------------------------
set(COMPASSD_LCM_TYPES heading_t calibration_t status_t raw_t command_t)
set(COMPASSD_LCM_TYPES_DIR ${CMAKE_CURRENT_SOURCE_DIR}/types)
set(COMPASSD_LCM_GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/lcmtypes)
set(_lcm_files "")
set(_cpp_headers "")
set(_py_files ${COMPASSD_LCM_GEN_DIR}/python/compassd/__init__.py)
set(_java_files "")
foreach(type ${COMPASSD_LCM_TYPES})
  list(APPEND _lcm_files ${COMPASSD_LCM_TYPES_DIR}/${type}.lcm)
  list(APPEND _cpp_headers ${COMPASSD_LCM_GEN_DIR}/cpp/compassd/${type}.hpp)
  list(APPEND _py_files ${COMPASSD_LCM_GEN_DIR}/python/compassd/${type}.py)
  list(APPEND _java_files ${COMPASSD_LCM_GEN_DIR}/java/compassd/${type}.java)
endforeach()
# Exported for the tests (test/lcm, test/integration).
set(COMPASSD_LCM_PYTHON_DIR ${COMPASSD_LCM_GEN_DIR}/python CACHE INTERNAL
    "Generated Python package 'compassd' (LCM types)")
set(COMPASSD_LCM_TYPES_DIR ${COMPASSD_LCM_TYPES_DIR} CACHE INTERNAL "The .lcm files")

add_custom_command(
  OUTPUT ${_cpp_headers}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${COMPASSD_LCM_GEN_DIR}/cpp
  COMMAND ${COMPASSD_LCM_GEN} --cpp --cpp-hpath ${COMPASSD_LCM_GEN_DIR}/cpp ${_lcm_files}
  DEPENDS ${_lcm_files} ${_compassd_lcm_gen_dep}
  COMMENT "lcm-gen --cpp: compassd LCM types"
  VERBATIM)
# lcm-gen --python appends to an existing __init__.py: start from scratch.
add_custom_command(
  OUTPUT ${_py_files}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${COMPASSD_LCM_GEN_DIR}/python
  COMMAND ${COMPASSD_LCM_GEN} --python --ppath ${COMPASSD_LCM_GEN_DIR}/python ${_lcm_files}
  DEPENDS ${_lcm_files} ${_compassd_lcm_gen_dep}
  COMMENT "lcm-gen --python: compassd LCM types"
  VERBATIM)
add_custom_target(compassd_lcmtypes_cpp DEPENDS ${_cpp_headers})
add_custom_target(compassd_lcmtypes_python ALL DEPENDS ${_py_files})

# Interface library carrying the generated C++ headers (as SYSTEM includes:
# the generated code is not ours to fix warnings in).
add_library(compassd_lcmtypes INTERFACE)
add_dependencies(compassd_lcmtypes compassd_lcmtypes_cpp)
target_include_directories(compassd_lcmtypes SYSTEM INTERFACE
  $<BUILD_INTERFACE:${COMPASSD_LCM_GEN_DIR}/cpp>)
target_link_libraries(compassd_lcmtypes INTERFACE ${_compassd_lcm_library})
# LCM 1.3.1's lcm_coretypes.h encodes doubles through an int64_t* cast of
# the double array (a strict-aliasing violation): at -O2 GCC then drops or
# reorders the stores and messages go out with stale values (seen here: a
# round trip returning 0.0). Every user of the generated code needs this.
target_compile_options(compassd_lcmtypes INTERFACE -fno-strict-aliasing)

# Java: compiled and packed into compassd-lcmtypes.jar against lcm.jar, for
# lcm-spy (compass-spy) and Java clients, with compassd.spy.CheckTypes
# (compass-spy --check). Only where a JDK is present. Java 8 bytecode: the
# jar runs on any JRE lcm.jar runs on.
# A cross build (arm64, armhf) takes the jars from the host: they are
# Architecture: all (the same files in /usr/share/java on the target), and
# the sysroot has no Java; compass-spy then ships in the ARM compassd-tools
# as in amd64's.
set(_compassd_jar_find_mode "")
if(CMAKE_CROSSCOMPILING)
  set(_compassd_jar_find_mode NO_CMAKE_FIND_ROOT_PATH)
endif()
find_package(Java COMPONENTS Development QUIET)
find_file(COMPASSD_LCM_JAR lcm.jar
          HINTS "${_compassd_lcm_prefix}/share/java" /usr/share/java /usr/local/share/java
          ${_compassd_jar_find_mode})
find_file(COMPASSD_JCHART2D_JAR jchart2d.jar HINTS /usr/share/java /usr/local/share/java
          ${_compassd_jar_find_mode})
set(COMPASSD_LCMTYPES_JAR "" CACHE INTERNAL "")
if(Java_FOUND AND COMPASSD_LCM_JAR)
  include(UseJava)
  set(_jar ${CMAKE_CURRENT_BINARY_DIR}/compassd-lcmtypes.jar)
  set(_classes ${CMAKE_CURRENT_BINARY_DIR}/lcmtypes/java-classes)
  add_custom_command(
    OUTPUT ${_java_files}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${COMPASSD_LCM_GEN_DIR}/java
    COMMAND ${COMPASSD_LCM_GEN} --java --jpath ${COMPASSD_LCM_GEN_DIR}/java ${_lcm_files}
    DEPENDS ${_lcm_files} ${_compassd_lcm_gen_dep}
    COMMENT "lcm-gen --java: compassd LCM types"
    VERBATIM)
  add_custom_command(
    OUTPUT ${_jar}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${_classes}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${_classes}
    COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn -source 8 -target 8 -cp ${COMPASSD_LCM_JAR}
            -d ${_classes} ${_java_files} ${CMAKE_CURRENT_SOURCE_DIR}/java/CheckTypes.java
    COMMAND ${Java_JAR_EXECUTABLE} cfm ${_jar} ${CMAKE_CURRENT_BINARY_DIR}/compassd-lcmtypes.manifest
            -C ${_classes} .
    DEPENDS ${_java_files} ${CMAKE_CURRENT_SOURCE_DIR}/java/CheckTypes.java
    COMMENT "javac + jar: compassd-lcmtypes.jar"
    VERBATIM)
  add_custom_target(compassd_lcmtypes_jar ALL DEPENDS ${_jar})
  # The manifest names lcm.jar (beside it in /usr/share/java, as Debian's
  # Java policy wants): `java -cp compassd-lcmtypes.jar` finds LCM's classes.
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/compassd-lcmtypes.manifest "Class-Path: lcm.jar\n")
  set(COMPASSD_LCMTYPES_JAR ${_jar} CACHE INTERNAL "compassd-lcmtypes.jar")
  # As Debian's Java policy names jars: NAME-VERSION.jar and a symlink
  # NAME.jar to it (what class paths, compass-spy among them, use).
  set(_versioned_jar compassd-lcmtypes-${PROJECT_VERSION}.jar)
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/install)
  file(CREATE_LINK ${_versioned_jar} ${CMAKE_CURRENT_BINARY_DIR}/install/compassd-lcmtypes.jar
       SYMBOLIC)
  install(FILES ${_jar} DESTINATION ${CMAKE_INSTALL_DATADIR}/java RENAME ${_versioned_jar}
          COMPONENT java)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/install/compassd-lcmtypes.jar
          DESTINATION ${CMAKE_INSTALL_DATADIR}/java COMPONENT java)
  message(STATUS "compassd_lcm: Java types jar with ${Java_JAVAC_EXECUTABLE}, ${COMPASSD_LCM_JAR}")
else()
  message(STATUS "compassd_lcm: no JDK or no lcm.jar: compassd-lcmtypes.jar and "
                 "compass-spy are not built (Debian: default-jdk-headless liblcm-java)")
endif()

# ---- the library ------------------------------------------------------------
add_library(compassd_lcm
  lcm_handle.cc           # RAII lcm_t with an explained creation error
  lcm_sockets.cc          # LCM's sockets: non-blocking send, channel filter (BPF)
  lcm_messages.cc         # record → message conversion
  rate_limiter.cc         # per-channel rate limiting
  lcm_publisher.cc        # LcmPublisher
  command_listener.cc     # command channel: strict validation, reset/save/mode
  command_auth.cc         # command key file, HMAC-SHA-256 (libsodium), instance id
)
target_include_directories(compassd_lcm PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>)
target_link_libraries(compassd_lcm PUBLIC compassd_core compassd_lcmtypes Threads::Threads)
# libsodium (Debian: libsodium-dev) for the command channel's MAC.
find_package(PkgConfig REQUIRED)
pkg_check_modules(COMPASSD_SODIUM REQUIRED IMPORTED_TARGET GLOBAL libsodium)
target_link_libraries(compassd_lcm PRIVATE PkgConfig::COMPASSD_SODIUM)
target_compile_definitions(compassd_lcm PRIVATE
  COMPASSD_VERSION_STRING="${PROJECT_VERSION}")
# The Python types are what the tests' clients decode with: generate them
# whenever the library is built (cheap), not only with `ninja all`.
add_dependencies(compassd_lcm compassd_lcmtypes_python)

# ---- compassctl ---------------------------------------------------------------
add_executable(compassctl compassctl.cc)
target_link_libraries(compassctl PRIVATE compassd_lcm)
install(TARGETS compassctl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT daemon)

# The command key (issue 14, lcm/command_auth.h): `cmake --install` into the
# running system (no DESTDIR) creates /etc/compassd/command.key when it is
# missing -- 32 random bytes, mode 0640, group "compass" (compassd.sysusers;
# run systemd-sysusers first, else root's group) -- with the compassctl just
# installed. An existing key is kept. Package builds (DESTDIR set) skip it:
# the package's postinst runs `compassctl create-key` on the target. The
# unit hands the key to the daemon (LoadCredential=); restart it after a
# new key.
option(COMPASSD_INSTALL_COMMAND_KEY
       "cmake --install (without DESTDIR, as root) creates /etc/compassd/command.key" ON)
if(COMPASSD_INSTALL_COMMAND_KEY)
  install(CODE "
    set(_compassctl \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}/compassctl\")
    if(NOT \"\$ENV{DESTDIR}\" STREQUAL \"\")
      message(STATUS \"command key: not created under DESTDIR (the package's postinst runs: compassctl create-key)\")
    elseif(NOT EXISTS /etc/compassd/command.key)
      file(MAKE_DIRECTORY /etc/compassd)
      execute_process(COMMAND \${_compassctl} create-key /etc/compassd/command.key
                      RESULT_VARIABLE _rc)
      if(NOT _rc EQUAL 0)
        message(WARNING \"command key: compassctl create-key failed (run it as root)\")
      endif()
    else()
      message(STATUS \"command key: /etc/compassd/command.key exists, kept\")
    endif()")
endif()

# ---- compass-spy --------------------------------------------------------------
# A shell script: runs lcm.spy.Spy from lcm.jar directly (Debian 12's
# /usr/bin/lcm-spy passes -Xincgc, which Java ≥ 10 rejects) with our jar on
# the class path. One script for the build tree (tests), one for install.
if(COMPASSD_LCMTYPES_JAR)
  set(COMPASS_SPY_JAVA ${Java_JAVA_EXECUTABLE})
  set(COMPASS_SPY_LCM_JAR ${COMPASSD_LCM_JAR})
  set(COMPASS_SPY_JCHART2D_JAR "${COMPASSD_JCHART2D_JAR}")
  set(COMPASS_SPY_TYPES_JAR ${COMPASSD_LCMTYPES_JAR})
  configure_file(compass-spy.in ${CMAKE_CURRENT_BINARY_DIR}/compass-spy @ONLY
                 FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE
                                  GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
  set(COMPASS_SPY_TYPES_JAR ${CMAKE_INSTALL_FULL_DATADIR}/java/compassd-lcmtypes.jar)
  configure_file(compass-spy.in ${CMAKE_CURRENT_BINARY_DIR}/install/compass-spy @ONLY)
  install(PROGRAMS ${CMAKE_CURRENT_BINARY_DIR}/install/compass-spy
          DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT tools)
endif()

# ---- install the types --------------------------------------------------------
# (components: the Debian packages compassd-lcmtypes-dev, python3-compassd;
# COMPASSD_PYTHON_DIR: src/packaging/install_dirs.cmake)
install(FILES ${_lcm_files} DESTINATION ${CMAKE_INSTALL_DATADIR}/compassd/lcmtypes COMPONENT dev)
install(FILES ${_cpp_headers} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/compassd/lcmtypes/compassd
        COMPONENT dev)
install(FILES ${_py_files} DESTINATION ${COMPASSD_PYTHON_DIR}/compassd COMPONENT python)
