// placeholder while being written
#include <stdexcept>
#include "tools/commands.h"
namespace testbed {
int RunMerge(int, char**) { throw std::runtime_error("testbed merge: not built yet"); }
}  // namespace testbed
