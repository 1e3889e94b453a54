# Unit tests of compassd_sim.
