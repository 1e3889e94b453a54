# Unit tests of compassd_lcm (no network: the file:// and memq:// LCM
# providers, and bytes fed straight to the command validator).
compassd_add_test(lcm_messages_test SOURCES lcm_messages_test.cc LIBS compassd_lcm)
compassd_add_test(lcm_rate_limiter_test SOURCES rate_limiter_test.cc LIBS compassd_lcm)
compassd_add_test(lcm_command_listener_test SOURCES command_listener_test.cc LIBS compassd_lcm)
compassd_add_test(lcm_publisher_test SOURCES lcm_publisher_test.cc LIBS compassd_lcm)
