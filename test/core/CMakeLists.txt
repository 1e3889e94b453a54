# Unit tests of compassd_core, one file per piece.
# (Owners add their compassd_add_test() calls below.)
