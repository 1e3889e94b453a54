# Unit tests of the daemon module (no real daemon process: see test/integration).
compassd_add_test(daemon_spsc_queue_test SOURCES spsc_queue_test.cc LIBS compassd_daemon)
compassd_add_test(daemon_persistence_test SOURCES persistence_test.cc
                  LIBS compassd_daemon compassd_sim)
compassd_add_test(daemon_realtime_loop_test SOURCES realtime_loop_test.cc
                  LIBS compassd_daemon compassd_sources compassd_sim)
