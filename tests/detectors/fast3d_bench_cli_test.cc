// `testbed bench --detector fast3d`: the closed loop on paper 001's places writes scores
// with the place-localisation measure, the detector's statistics, a row in the
// experiment database and a report. Small: the one-pattern preset, 1 scene of 6 views.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>
#include "tests/cli_test_util.h"

namespace fs = std::filesystem;

namespace {

TEST(Fast3dBenchCli, PatternProducesPlaceScoresDatabaseRowAndReport) {
  const fs::path root = cli_test::MakeTempRoot("fast3d_bench_cli");
  const cli_test::BenchRun b =
      cli_test::RunBench(root, "fast3d", "--preset p001_pattern --detector fast3d --scenes 1 --seed 3 --threads 2 --no-vsd",
                         R"({"places_preset": "p001_pattern"})");
  ASSERT_EQ(b.result.code, 0) << b.result.out;
  EXPECT_TRUE(cli_test::HasBenchFiles(b));
  const nlohmann::json& s = b.scores;
  EXPECT_EQ(s.at("detector"), "fast3d");
  ASSERT_TRUE(s.contains("place_localisation_rate")) << s.dump();
  // 6 views at -75..75 deg; a broken pipeline localises none (seeds 1-3 gave 5-6 of 6).
  EXPECT_GE(s.at("place_localisation_rate").get<double>(), 0.5) << s.dump();
  ASSERT_TRUE(s.contains("place_position_error_m")) << s.dump();
  EXPECT_LT(s.at("place_position_error_m").get<double>(), 0.02) << s.dump();
  EXPECT_LT(s.at("place_angle_error_deg").get<double>(), 1.0) << s.dump();
  // The place measure by knob: one scene, so one ambient value holding every place image,
  // with the headline rates.
  const nlohmann::json& pk = s.at("breakdowns").at("place_knobs");
  ASSERT_TRUE(pk.contains("ambient")) << pk.dump();
  ASSERT_EQ(pk.at("ambient").size(), 1u) << pk.dump();
  const nlohmann::json& row = pk.at("ambient").begin().value();
  EXPECT_EQ(row.at("images").get<int>(), s.at("breakdowns").at("places").begin().value().at("images").get<int>());
  EXPECT_DOUBLE_EQ(row.at("localisation_rate").get<double>(), s.at("place_localisation_rate").get<double>());
  EXPECT_DOUBLE_EQ(row.at("matched_rate").get<double>(), s.at("place_matched_rate").get<double>());
  ASSERT_TRUE(s.contains("detector_stats")) << s.dump();
  EXPECT_GT(s.at("detector_stats").at("query").at("mean_descriptors").get<double>(), 10) << s.dump();
  fs::remove_all(root);
}

}  // namespace
