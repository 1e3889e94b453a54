// Implementation follows (owner: sim).
#include "io/csv_writer.h"
