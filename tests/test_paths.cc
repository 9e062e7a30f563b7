#include "tests/test_paths.h"

namespace testbed::test {
const char* SourceDir() { return TESTBED_SOURCE_DIR_VALUE; }
const char* BinDir() { return TESTBED_BIN_DIR_VALUE; }
}  // namespace testbed::test
