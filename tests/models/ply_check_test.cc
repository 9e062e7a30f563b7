// Broken PLY files are one-line errors naming the problem, never a crash (issue 19, item 2,
// now from the native reader, models/ply_reader.cc:
// a truncated binary body segfaulted in assimp, face indices past the vertex count aborted
// it, and a body shorter than its header loaded as fewer vertices).
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include "models/model_io.h"
#include "tests/test_util.h"

namespace {

namespace fs = std::filesystem;
using testbed::LoadMesh;

// A binary little-endian PLY of one tetrahedron: `vertices` claimed in the header, 4
// written (float x y z), 4 faces (uchar count, int indices), `body_bytes` of the body kept
// (-1: all).
std::string BinaryTetra(int vertices_claimed, int bad_index = -1, long body_bytes = -1, float x0 = 0.f) {
  std::string h = "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(vertices_claimed) +
                  "\nproperty float x\nproperty float y\nproperty float z\nelement face 4\n"
                  "property list uchar int vertex_indices\nend_header\n";
  std::string body;
  const float v[4][3] = {{x0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (const auto& p : v) body.append(reinterpret_cast<const char*>(p), sizeof(p));
  const int f[4][3] = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, bad_index >= 0 ? bad_index : 3}};
  for (const auto& t : f) {
    body.push_back(3);
    body.append(reinterpret_cast<const char*>(t), sizeof(t));
  }
  if (body_bytes >= 0) body.resize(static_cast<std::size_t>(body_bytes));
  return h + body;
}

std::string ErrorLoading(const fs::path& dir, const std::string& name, const std::string& bytes) {
  const fs::path p = dir / name;
  std::ofstream(p, std::ios::binary) << bytes;
  try {
    LoadMesh(p);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(PlyCheck, ValidFileLoads) {
  const fs::path d = testbed::test::TempDir("ply_ok");
  EXPECT_EQ(ErrorLoading(d, "ok.ply", BinaryTetra(4)), "");
  const std::string ascii =
      "ply\nformat ascii 1.0\ncomment made by hand\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  EXPECT_EQ(ErrorLoading(d, "ascii.ply", ascii), "");
}

TEST(PlyCheck, BrokenFilesNameTheProblem) {
  const fs::path d = testbed::test::TempDir("ply_bad");
  struct Case {
    const char* name;
    std::string bytes;
    const char* expect;
  };
  const Case cases[] = {
      {"truncated.ply", BinaryTetra(4, -1, 60), "element 'face': the file ends (truncated): 4 records need at least 52 bytes, 12 are left"},
      {"index.ply", BinaryTetra(4, 7), "vertex index 7 outside 0..4"},
      {"claims.ply", BinaryTetra(1000), "the file ends (truncated)"},
      {"nan.ply", BinaryTetra(4, -1, -1, std::numeric_limits<float>::quiet_NaN()), "x is not finite"},
      {"huge.ply", "ply\nformat ascii 1.0\nelement vertex 99999999999\nend_header\n", "above the limit"},
      {"notply.ply", "solid cube\n", "expected 'ply'"},
      {"noend.ply", "ply\nformat ascii 1.0\nelement vertex 3\n", "ends before end_header"},
      {"type.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n0\n",
       "unknown property type 'float128'"},
      {"text.ply",
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
       "end_header\n0 zero 0\n",
       "'zero' is not a number"},
      // The fuzzer's first input that crashed the native reader: no property named x (a
      // message about the element before its first record dereferenced no record).
      {"noxyz.ply",
       "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float \\u0000x\nproperty float y\n"
       "property float z\nend_header\n0123456789ab",
       "PLY element 'vertex': vertices need properties x, y and z"},
      {"count.ply", "ply\nformat ascii 1.0\nelement vertex 200000000\nproperty float x\nproperty float y\n"
                    "property float z\nend_header\n0 0 0\n",
       "200000000 records need at least 1200000000 bytes, 6 are left"},
      {"formfeed.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float\fx\nend_header\n0\n",
       "PLY header line 4: control character 0x0C"},
      {"texcoord.ply",
       "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
       "element face 1\nproperty list uchar int vertex_indices\nproperty list uchar float texcoord\nend_header\n",
       "face 'texcoord' lists are not supported"},
  };
  for (const Case& c : cases) {
    const std::string e = ErrorLoading(d, c.name, c.bytes);
    EXPECT_NE(e.find(c.expect), std::string::npos) << c.name << ": " << e;
    EXPECT_NE(e.find(c.name), std::string::npos) << c.name << ": the file is named: " << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << c.name << ": one line: " << e;
  }
}

}  // namespace
