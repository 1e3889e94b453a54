// Implementation follows (owner: sim).
#include "sim/scenario_simulator.h"
