// Implementation follows (owner: sim).
#include "io/replay_reader.h"
