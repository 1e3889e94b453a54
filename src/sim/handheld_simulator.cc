// Implementation follows (owner: sim).
#include "sim/handheld_simulator.h"
