// placeholder while being written
#include <stdexcept>
#include "tools/commands.h"
namespace testbed {
int RunReport(int, char**) { throw std::runtime_error("testbed report: not built yet"); }
}  // namespace testbed
