// placeholder while being written
#include <stdexcept>
#include "tools/commands.h"
namespace testbed {
int RunBench(int, char**) { throw std::runtime_error("testbed bench: not built yet"); }
}  // namespace testbed
