// Implementation follows (owner: sim).
#include "io/replay_format.h"
