// A seeded mutation fuzzer over every reader of user input (issue 19): scene, preset,
// sensor and model-manifest JSON, PLY (ASCII and binary), OBJ and glTF meshes, and the
// BOP results CSV. Each reader gets valid seed inputs mutated by a deterministic stream
// (byte flips, deletions, insertions of hostile tokens, duplicated spans, truncation);
// every mutated input must either read or fail with a std::exception carrying a message.
// A crash kills the test, a hang trips ctest's timeout, and an input slower than
// kSlowInputS fails the test with its reader and index.
//
// CI runs a short version (kDefaultIterations per reader). Run it longer with
//   TESTBED_FUZZ_ITERATIONS=100000 ./build/tests/fuzz_readers_test
// and one reader with --gtest_filter=FuzzReaders.Ply; TESTBED_FUZZ_FIRST=N skips reading
// the inputs below N (to split a long run); TESTBED_FUZZ_PRINT=1 prints each refusal. The input being read is always in
// $TMPDIR/fuzz_readers_test_PID_fuzz_READER/last_input (kept when the process dies or a
// check fails), and input k of a reader is the same on every machine.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "core/random.h"
#include "eval/results_io.h"
#include "models/manifest.h"
#include "models/model_io.h"
#include "models/primitives.h"
#include "scenes/preset.h"
#include "scenes/scene_io.h"
#include "sim/sensor.h"
#include "tests/test_paths.h"
#include "tests/test_util.h"

namespace fs = std::filesystem;

namespace testbed {
namespace {

constexpr int kDefaultIterations = 400;
constexpr double kSlowInputS = 5.0;

// TESTBED_FUZZ_FIRST=N: inputs below N are generated (the stream stays the same) but not
// read, so a long run can be split: FIRST=50000 ITERATIONS=100000 reads inputs 50000-99999.
int FirstInput() {
  if (const char* v = std::getenv("TESTBED_FUZZ_FIRST")) return std::max(0, std::atoi(v));
  return 0;
}

int Iterations(int default_count) {
  if (const char* v = std::getenv("TESTBED_FUZZ_ITERATIONS")) return std::max(1, std::atoi(v));
  return default_count;
}

// Tokens that have broken parsers before: deep nesting, huge and non-finite numbers,
// negative counts, path escapes, PLY keywords.
const std::vector<std::string>& HostileTokens() {
  static const std::vector<std::string> t = {
      "{", "}", "[", "]", "\"", ",", ":", "null", "true", "-1", "0", "1e400", "-1e308",
      "99999999999999999999", "2147483648", "nan", "inf", "1e9", "../../x", "\\u0000", "\n",
      "[[[[[[[[[[[[[[[[", "element vertex 1000000000\n", "property list uchar int vertex_indices\n",
      "end_header\n", "f 1 2 999999\n", "v nan 0 0\n", "vt 1e400 0\n", "\xff\xfe", std::string(1, '\0')};
  return t;
}

// One mutated copy of `seed`: 1-4 edits drawn from `rng`.
std::string Mutate(const std::string& seed, RandomStream& rng) {
  std::string s = seed;
  const int edits = rng.UniformInt(1, 4);
  for (int e = 0; e < edits; ++e) {
    const std::size_t n = s.size();
    const std::size_t at = n ? static_cast<std::size_t>(rng.Next() % n) : 0;
    const std::size_t len = std::min<std::size_t>(n - at, 1 + rng.Next() % 64);
    switch (rng.UniformInt(0, 5)) {
      case 0:  // flip a byte
        if (n) s[at] = static_cast<char>(rng.Next() & 0xFF);
        break;
      case 1:  // delete a span
        s.erase(at, len);
        break;
      case 2: {  // insert a hostile token
        const auto& t = HostileTokens();
        s.insert(at, t[rng.Next() % t.size()]);
        break;
      }
      case 3:  // duplicate a span
        s.insert(at, s.substr(at, len));
        break;
      case 4:  // truncate
        s.resize(at);
        break;
      default: {  // replace a digit run by a hostile number
        const std::size_t d = s.find_first_of("0123456789", at);
        if (d == std::string::npos) break;
        const std::size_t end = s.find_first_not_of("0123456789.", d);
        static const char* kNums[] = {"1e400", "-1", "4294967296", "1e-320", "nan", "99999999999"};
        s.replace(d, (end == std::string::npos ? s.size() : end) - d, kNums[rng.Next() % 6]);
      }
    }
  }
  return s;
}

struct FuzzStats {
  int accepted = 0, refused = 0;
};

// Feeds `iterations` mutations of each seed to `read` (which gets the input's file path,
// written as `file_name` inside a scratch folder), and fails on an exception without a
// message or an input slower than kSlowInputS.
FuzzStats Fuzz(const std::string& reader, const std::vector<std::string>& seeds, const std::string& file_name,
               const std::function<void(const fs::path&)>& read, int iterations) {
  const fs::path dir = test::TempDir("fuzz_" + reader);
  const fs::path input = dir / file_name;
  FuzzStats stats;
  std::uint64_t name_key = 1469598103934665603ull;  // FNV-1a of the reader's name
  for (unsigned char c : reader) name_key = (name_key ^ c) * 1099511628211ull;
  RandomStream rng(HashKey({0xF022ull, name_key}));
  const int first = FirstInput();
  for (int k = 0; k < iterations; ++k) {
    const std::string text = Mutate(seeds[static_cast<std::size_t>(k) % seeds.size()], rng);
    if (k < first) continue;
    { std::ofstream(input, std::ios::binary) << text; }
    { std::ofstream(dir / "last_input", std::ios::binary) << text; }
    const auto t0 = std::chrono::steady_clock::now();
    try {
      read(input);
      ++stats.accepted;
    } catch (const std::exception& e) {
      ++stats.refused;
      if (std::getenv("TESTBED_FUZZ_PRINT")) std::printf("%s %d: %s\n", reader.c_str(), k, e.what());
      EXPECT_GT(std::string(e.what()).size(), 0u) << reader << " input " << k << ": empty message";
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_LT(s, kSlowInputS) << reader << " input " << k << " took " << s << " s";
    if (::testing::Test::HasFailure()) break;  // keep last_input for reproduction
  }
  std::printf("%s: inputs %d-%d, %d read, %d refused with an error\n", reader.c_str(), std::min(first, iterations),
              iterations - 1, stats.accepted, stats.refused);
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
  return stats;
}

fs::path Asset(const std::string& rel) { return fs::path(TESTBED_SOURCE_DIR) / "assets" / rel; }

// Seeds written by the project's own writers, so they are valid by construction.
std::string MeshSeed(const std::string& ext, bool binary_ply = false) {
  const fs::path dir = test::TempDir("fuzz_seed");
  const Mesh m = MakeBox(Eigen::Vector3f(0.1f, 0.05f, 0.02f));
  const fs::path f = dir / ("seed." + ext);
  if (ext == "ply") {
    SavePly(m, f, 1000.0, binary_ply);
  } else if (ext == "obj") {
    SaveObj(m, f);
  } else {
    SaveGltf(m, f);
  }
  std::string s = test::ReadFile(f);
  fs::remove_all(dir);
  return s;
}

}  // namespace

TEST(FuzzReaders, SceneJson) {
  const std::vector<std::string> seeds = {test::ReadFile(Asset("scenes/example_scene.json"))};
  const FuzzStats st = Fuzz("scene", seeds, "scene.json",
                            [](const fs::path& p) { ParseScene(test::ReadFile(p), p.string()); },
                            Iterations(kDefaultIterations * 3));
  EXPECT_GT(st.refused, 0) << "no mutation was refused: the fuzzer is not reaching the parser";
}

TEST(FuzzReaders, PresetJson) {
  const std::vector<std::string> seeds = {test::ReadFile(Asset("scenes/tabletop_basic.json")),
                                          test::ReadFile(Asset("scenes/tools_textureless.json"))};
  const FuzzStats st = Fuzz("preset", seeds, "preset.json",
                            [](const fs::path& p) { ParsePreset(test::ReadFile(p), p.string()); },
                            Iterations(kDefaultIterations * 3));
  EXPECT_GT(st.refused, 0);
}

TEST(FuzzReaders, SensorJson) {
  const std::vector<std::string> seeds = {test::ReadFile(Asset("sensors/kinect_v1.json")),
                                          test::ReadFile(Asset("sensors/zed_2k.json"))};
  const FuzzStats st = Fuzz("sensor", seeds, "sensor.json",
                            [](const fs::path& p) { ParseSensorPreset(test::ReadFile(p), p.string()); },
                            Iterations(kDefaultIterations * 3));
  EXPECT_GT(st.refused, 0);
}

TEST(FuzzReaders, ModelManifest) {
  const fs::path dir = test::TempDir("fuzz_manifest_mesh");
  { std::ofstream(dir / "box.ply", std::ios::binary) << MeshSeed("ply"); }
  const std::string seed = R"({"id": 77, "name": "fuzz_box", "file": ")" + (dir / "box.ply").string() +
                           R"(", "units": "m", "category": "part", "textured": false,
  "symmetries_discrete": [[-1, 0, 0, 0, 0, -1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]]})";
  const FuzzStats st = Fuzz("manifest", {seed}, "manifest.json",
                            [](const fs::path& p) { models_internal::ParseManifest(p); },
                            Iterations(kDefaultIterations * 3));
  EXPECT_GT(st.refused, 0);
  fs::remove_all(dir);
}

// Hand-made PLY seeds for what SavePly does not write: quads and a pentagon, no normals,
// s / t coordinates, ushort colours, ushort / uint lists, an extra element; big-endian.
std::vector<std::string> ExtraPlySeeds() {
  const std::string ascii =
      "ply\nformat ascii 1.0\nelement vertex 6\nproperty double x\nproperty double y\nproperty double z\n"
      "property float s\nproperty float t\nproperty ushort red\nproperty ushort green\nproperty ushort blue\n"
      "element face 3\nproperty list ushort uint vertex_index\nelement edge 1\nproperty int vertex1\n"
      "property int vertex2\nend_header\n0 0 0 0 0 65535 0 0\n1 0 0 1 0 0 65535 0\n1 1 0 1 1 0 0 65535\n"
      "0 1 0 0 1 9 9 9\n0.2 0.2 0 .2 .2 1 2 3\n0 0 1 0 0 4 5 6\n4 0 1 2 3\n4 0 1 4 3\n5 0 1 2 3 5\n0 1\n";
  std::string be = "ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                   "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nelement face 2\n"
                   "property list uchar short vertex_indices\nend_header\n";
  const float v[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  for (const auto& p : v) {
    for (float c : p) {
      std::uint32_t u;
      std::memcpy(&u, &c, 4);
      for (int k = 3; k >= 0; --k) be.push_back(static_cast<char>((u >> (8 * k)) & 0xFF));
    }
    be += "\x10\x80\xF0";
  }
  be += std::string("\x03\x00\x00\x00\x01\x00\x02\x04\x00\x00\x00\x01\x00\x02\x00\x03", 16);
  return {ascii, be};
}

TEST(FuzzReaders, Ply) {
  std::vector<std::string> seeds = {MeshSeed("ply", false), MeshSeed("ply", true)};
  const fs::path d = test::TempDir("fuzz_ply_seeds");
  for (const std::string& s : ExtraPlySeeds()) {
    { std::ofstream(d / "seed.ply", std::ios::binary) << s; }
    EXPECT_NO_THROW(LoadMesh(d / "seed.ply")) << "seed " << seeds.size() << " does not load";
    seeds.push_back(s);
  }
  fs::remove_all(d);
  const FuzzStats st =
      Fuzz("ply", seeds, "mesh.ply", [](const fs::path& p) { LoadMesh(p); }, Iterations(kDefaultIterations));
  EXPECT_GT(st.refused, 0);
}

// OBJ: what SaveObj writes, and a hand-written file of the statements the native reader
// (models/obj_reader.cc) handles: objects and groups, usemtl runs, quads and a pentagon,
// negative and v/vt/vn indices, homogeneous v, a continued line.
const char kObjSeed[] =
    "mtllib none.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0 1\nv 0.5 0.5 1\nvt 0 0\nvt 1 0 0\nvt 1 1\n"
    "vn 0 0 1\nvn 0 0.6 0.8\no a\ns 1\nusemtl red\nf 1/1/1 2/2/1 3/3/2 4/1/2\ng part one\nf -5//-1 -4//-1 -1//-2\n"
    "usemtl blue\nf 1 2 3 4 5\no a\nf 2 3 \\\n 5\nl 1 2\n# end\n";

TEST(FuzzReaders, Obj) {
  const FuzzStats st = Fuzz("obj", {MeshSeed("obj"), kObjSeed}, "mesh.obj", [](const fs::path& p) { LoadMesh(p); },
                            Iterations(kDefaultIterations));
  EXPECT_GT(st.accepted, 0);
  EXPECT_GT(st.refused, 0);
}

// The MTL beside an OBJ (newmtl, Kd, map_Kd with options; a texture that may be missing).
TEST(FuzzReaders, Mtl) {
  const std::string seed =
      "# lib\nnewmtl red\nKd 1 0 0\nKa 0 0 0\nd 1\nillum 2\n\nnewmtl tex\nKd 0.8 0.8 0.8\n"
      "map_Kd -clamp on -s 1 1 1 t.png\nnewmtl red\nKd 0.5\n";
  const FuzzStats st = Fuzz("mtl", {seed}, "mesh.mtl",
                            [](const fs::path& p) {
                              const fs::path obj = p.parent_path() / "mesh.obj";
                              if (!fs::exists(obj)) {
                                std::ofstream(obj) << "mtllib mesh.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\n"
                                                      "usemtl red\nf 1/1 2/1 3/1\nusemtl tex\nf 3/1 2/1 1/1\n";
                                Texture t;
                                t.width = t.height = 2;
                                t.rgb.assign(12, 200);
                                SaveTexture(t, p.parent_path() / "t.png");
                              }
                              LoadMesh(obj);
                            },
                            Iterations(kDefaultIterations));
  EXPECT_GT(st.accepted, 0);
  EXPECT_GT(st.refused, 0);
}

TEST(FuzzReaders, Gltf) {
  const FuzzStats st = Fuzz("gltf", {MeshSeed("gltf")}, "mesh.gltf", [](const fs::path& p) { LoadMesh(p); },
                            Iterations(kDefaultIterations));
  EXPECT_GT(st.refused, 0);
}

TEST(FuzzReaders, ResultsCsv) {
  const std::string seed =
      "scene_id,im_id,obj_id,score,R,t,time\n"
      "0,0,1,0.9,1 0 0 0 1 0 0 0 1,10 -20 700,0.25\n"
      "0,1,2,0.5,0 -1 0 1 0 0 0 0 1,0 0 650.5,0.3\n"
      "3,7,12,1e-3,1 0 0 0 0 -1 0 1 0,-5 5 900,-1\n";
  const FuzzStats st = Fuzz("results_csv", {seed}, "results.csv",
                            [](const fs::path& p) { ParsePoseResults(test::ReadFile(p), p.string()); },
                            Iterations(kDefaultIterations * 3));
  EXPECT_GT(st.refused, 0);
}

}  // namespace testbed
