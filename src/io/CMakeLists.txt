# compassd_io: the replay CSV format (reader, writers). No dependency beyond
# the core vocabulary (ImuSample) and Eigen.
add_library(compassd_io
  replay_format.cc   # ReplayRecording helpers
  replay_reader.cc   # ReplayReader, ReadReplayFile
  csv_writer.cc      # CsvWriter
  replay_writer.cc   # ReplayWriter (input format, e.g. compass-sim)
)
target_include_directories(compassd_io PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>)
target_link_libraries(compassd_io PUBLIC compassd_core Eigen3::Eigen)

# compassd_io_lcmlog: LCM log files (lcm-logger's format) as replay input,
# read with LCM's own log API; needs the generated types of the lcm module
# (added after this one: linked by name, resolved at generation).
if("lcm" IN_LIST COMPASSD_MODULES)
  add_library(compassd_io_lcmlog
    lcm_log_reader.cc  # LcmLogReader, ReadLcmLogRecording
  )
  target_include_directories(compassd_io_lcmlog PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>)
  target_link_libraries(compassd_io_lcmlog PUBLIC compassd_io compassd_lcmtypes)
endif()
