# Unit tests of compassd_io.
compassd_add_test(replay_reader_test SOURCES replay_reader_test.cc LIBS compassd_io)
compassd_add_test(replay_writer_test SOURCES replay_writer_test.cc LIBS compassd_io)
# LCM logs (io/lcm_log_reader.h): round trip through LCM's writer, each kind
# of bad log and the regressions of libFuzzer's lcm_log_fuzzer (test/fuzz).
if(TARGET compassd_io_lcmlog)
  compassd_add_test(lcm_log_reader_test SOURCES lcm_log_reader_test.cc LIBS compassd_io_lcmlog)
endif()
