# Unit tests of compassd_io.
compassd_add_test(replay_reader_test SOURCES replay_reader_test.cc LIBS compassd_io)
compassd_add_test(replay_writer_test SOURCES replay_writer_test.cc LIBS compassd_io)
# Bounded, seeded mutation fuzzing of the reader (test/fuzz_mutator.h).
compassd_add_test(replay_reader_fuzz_test SOURCES replay_reader_fuzz_test.cc LIBS compassd_io)
target_include_directories(replay_reader_fuzz_test PRIVATE ${PROJECT_SOURCE_DIR}/test)
# LCM logs (io/lcm_log_reader.h): round trip through LCM's writer, each kind
# of bad log, and bounded mutation fuzzing.
if(TARGET compassd_io_lcmlog)
  compassd_add_test(lcm_log_reader_test SOURCES lcm_log_reader_test.cc LIBS compassd_io_lcmlog)
  compassd_add_test(lcm_log_reader_fuzz_test SOURCES lcm_log_reader_fuzz_test.cc
                    LIBS compassd_io_lcmlog)
  target_include_directories(lcm_log_reader_fuzz_test PRIVATE ${PROJECT_SOURCE_DIR}/test)
endif()
