// placeholder while being written
#include <stdexcept>
#include "tools/commands.h"
namespace testbed {
int RunRuns(int, char**) { throw std::runtime_error("testbed runs: not built yet"); }
}  // namespace testbed
