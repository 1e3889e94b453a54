# Unit tests of compassd_io.
