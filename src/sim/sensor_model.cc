// Implementation follows (owner: sim).
#include "sim/sim_types.h"
