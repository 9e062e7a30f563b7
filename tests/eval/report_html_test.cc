// Page pieces shared by the report pages (eval/report_html.h).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "eval/report_html.h"

namespace testbed {
namespace {

TEST(ReportHtml, NotesListEscapesAndIsEmptyWithoutNotes) {
  EXPECT_EQ(report_html::NotesHtml({}), "");
  EXPECT_EQ(report_html::NotesHtml({"a < b", "c"}),
            "<h2>Notes</h2>\n<ul id=\"notes\">\n<li>a &lt; b</li>\n<li>c</li>\n</ul>\n");
}

TEST(ReportHtml, ReferenceNoteNamesWhatThePageChecks) {
  const std::string n = report_html::ReferenceNote("its scores check the scoring and the noise model");
  EXPECT_EQ(n,
            "<div class=\"note reference\" id=\"reference-note\"><b>gt-perturbed: reference detector, not a "
            "pipeline.</b> Its estimates are the ground-truth poses with added noise; its scores check the "
            "scoring and the noise model, not a detection method.</div>\n");
}

}  // namespace
}  // namespace testbed
