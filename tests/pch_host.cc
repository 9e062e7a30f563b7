// The target that owns the tests' precompiled header (tests/CMakeLists.txt); every test
// reuses it. It has no tests of its own.
#include <gtest/gtest.h>
