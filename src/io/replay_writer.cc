// Implementation follows (owner: sim).
#include "io/replay_writer.h"
