// placeholder while being written
#include <stdexcept>
#include "tools/commands.h"
namespace testbed {
int RunEval(int, char**) { throw std::runtime_error("testbed eval: not built yet"); }
}  // namespace testbed
