compassd_add_test(sources_test SOURCES sources_test.cc LIBS compassd_sources)
