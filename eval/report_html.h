#pragma once
// Pieces shared by the self-contained HTML report pages of eval/ (the run and sweep pages
// of report.cc, the experiment page of report_experiment.cc, the optimisation study page):
// escaping, number formatting, the page head with the inlined Vega scripts and CSS,
// Vega-Lite chart specs and their <div>/<script> pairs, atomic file writes.
//
//   std::vector<Chart> charts = {{"time", "time", BaseSpec("time per image", values)}};
//   html << PageHead("my page", FindVegaScripts()) << "</head><body>" << ChartsHtml(charts)
//        << "<script>" << EmbedScript() << "</script></body></html>";
// Internal to eval/: include it from eval/*.cc only.
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "eval/report.h"

namespace testbed::report_html {

std::string ReadText(const std::filesystem::path& file);  // throws "<file>: cannot read"
// Writes FILE.tmp, then renames it over FILE (nothing half-written is left at FILE).
void WriteText(const std::filesystem::path& file, const std::string& text);
std::string Html(const std::string& s);            // & < > " escaped
std::string ScriptSafeJs(const std::string& s);    // safe inside <script>
std::string ScriptSafeJson(const std::string& s);  // safe inside <script type="application/json">
// Fixed `digits` decimals; tiny non-zero values in %g; inf / -inf / nan spelled out.
std::string Num(double v, int digits = 3);

struct Chart {
  std::string id;     // unique in the page: div chart-ID, script spec-ID
  std::string title;
  nlohmann::ordered_json spec;  // a Vega-Lite spec
};
// A Vega-Lite v5 spec: title, 420 x 260, inline data values.
nlohmann::ordered_json BaseSpec(const std::string& title, const nlohmann::ordered_json& values);
nlohmann::ordered_json Axis(const std::string& field, const std::string& type, const std::string& title);
// <div class="charts"> with one div per chart, then each spec as application/json.
std::string ChartsHtml(const std::vector<Chart>& charts);
// Doctype, <head> start (title, CSS, the three inlined scripts); the caller closes </head>.
std::string PageHead(const std::string& title, const VegaScripts& scripts);
// The note on the reference detector gt-perturbed: "... with added noise; CLAUSE, not a
// detection method." (clause: what its page checks, e.g. "its scores check the scoring").
std::string ReferenceNote(const std::string& clause);
// <h2>Notes</h2> and the list of notes; "" without notes.
std::string NotesHtml(const std::vector<std::string>& notes);
// obj_id -> model name for a dataset the testbed generated (`testbed_run`, or DIR holds
// run_identity.json): its ids are the model library's. Empty for any other dataset,
// whose ids the library does not name, and when the library cannot be read.
std::map<int, std::string> LibraryObjectNames(const std::filesystem::path& dataset_dir, bool testbed_run);
// "3 drill" when `names` knows obj_id 3, else "3".
std::string ObjectLabel(int obj_id, const std::map<int, std::string>& names);
// The script that embeds every div.chart[data-spec] (put it last in <body>).
const char* EmbedScript();

}  // namespace testbed::report_html
