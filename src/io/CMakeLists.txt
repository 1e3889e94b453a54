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
