// placeholder while being written
#include <stdexcept>
#include "tools/commands.h"
namespace testbed {
int RunDetect(int, char**) { throw std::runtime_error("testbed detect: not built yet"); }
}  // namespace testbed
