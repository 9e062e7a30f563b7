#pragma once
// Where the tests find the checkout and the built binaries. The paths are compiled into
// one object file (test_paths.cc), not into every test, so a second checkout's tests
// reuse the compiler cache.
namespace testbed::test {
const char* SourceDir();  // the checkout (assets/, tools/, ...)
const char* BinDir();     // build/bin (the testbed binary)
}  // namespace testbed::test

#define TESTBED_SOURCE_DIR ::testbed::test::SourceDir()
#define TESTBED_BIN_DIR ::testbed::test::BinDir()
