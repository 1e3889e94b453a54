# Unit tests of compassd_io.
compassd_add_test(replay_reader_test SOURCES replay_reader_test.cc LIBS compassd_io)
compassd_add_test(replay_writer_test SOURCES replay_writer_test.cc LIBS compassd_io)
