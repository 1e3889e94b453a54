# Tests of the command-line tools: run the built binaries through CTest.
