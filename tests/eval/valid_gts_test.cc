// ValidGtMask (eval/bop_scoring.h): the valid GTs BOP19 AR and the papers' measures share.
#include <gtest/gtest.h>

#include <map>
#include <vector>

#include "eval/bop_scoring.h"

namespace testbed {
namespace {

BopImage ImageOf(const std::vector<std::pair<int, double>>& obj_visib) {
  BopImage img;
  int gt_id = 0;
  for (const auto& [obj, visib] : obj_visib) {
    BopGt g;
    g.gt_id = gt_id++;
    g.obj_id = obj;
    g.visib_fract = visib;
    img.gts.push_back(g);
  }
  return img;
}

TEST(ValidGtMask, TakesTheMostVisibleInstancesOfEachTarget) {
  // Object 1 three times (0.2, 0.9, 0.5), object 2 once, object 3 not a target.
  const BopImage img = ImageOf({{1, 0.2}, {1, 0.9}, {2, 0.05}, {1, 0.5}, {3, 1.0}});
  EXPECT_EQ(ValidGtMask(img, {{1, 2}, {2, 1}}), (std::vector<bool>{false, true, true, true, false}));
  EXPECT_EQ(ValidGtMask(img, {{1, 1}}), (std::vector<bool>{false, true, false, false, false}));
  // More instances asked than present: all of them.
  EXPECT_EQ(ValidGtMask(img, {{1, 5}}), (std::vector<bool>{true, true, false, true, false}));
  EXPECT_EQ(ValidGtMask(img, {}), (std::vector<bool>(5, false)));
}

TEST(ValidGtMask, TiesKeepGtOrder) {
  const BopImage img = ImageOf({{4, 0.5}, {4, 0.5}, {4, 0.5}});
  EXPECT_EQ(ValidGtMask(img, {{4, 2}}), (std::vector<bool>{true, true, false}));
  EXPECT_EQ(ValidGtMask(img, {{4, 0}}), (std::vector<bool>(3, false)));
}

}  // namespace
}  // namespace testbed
