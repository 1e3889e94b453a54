# Command-line tools installed beside the daemon.
# compass-replay and compass-sim: see src/tools/compass_replay.cc, compass_sim.cc.
# compass-bench: see src/tools/compass_bench.cc.
# (Owners add their add_executable() calls below.)
