// Pieces shared by the HTML report pages (see report_html.h).
#include "eval/report_html.h"

#include "models/model_library.h"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace testbed::report_html {

namespace fs = std::filesystem;
using ojson = nlohmann::ordered_json;

namespace {
const char* const kCss = R"css(
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:24px auto;max-width:1100px;color:#222;padding:0 16px}
h1{font-size:1.6em;margin-bottom:4px}h2{margin-top:32px;border-bottom:1px solid #ddd;padding-bottom:4px}
.sub{color:#666;margin-top:0}
.note{background:#fff6d6;border:1px solid #e8c65a;padding:8px 12px;border-radius:6px;margin:12px 0}
.cards{display:flex;flex-wrap:wrap;gap:10px}
.card{border:1px solid #ddd;border-radius:8px;padding:10px 14px;min-width:120px;background:#fafafa}
.card .v{font-size:1.5em;font-weight:600}.card .k{color:#666;font-size:.85em}
table{border-collapse:collapse;margin:8px 0;max-width:100%}td,th{border:1px solid #ddd;padding:4px 8px;text-align:left;vertical-align:top;overflow-wrap:anywhere}
table.info{table-layout:fixed;width:100%}table.info th{width:16em}
th{background:#f2f2f2}td.n{text-align:right;font-variant-numeric:tabular-nums}
pre{margin:0;font-size:.85em;white-space:pre-wrap;overflow-wrap:anywhere}
details.raw{margin:4px 0;border:1px solid #e4e4e4;border-radius:6px;padding:4px 10px}details.raw summary{cursor:pointer;font-weight:600}
details.raw pre{max-height:32em;overflow:auto;margin-top:6px}
.charts{display:flex;flex-wrap:wrap;gap:16px}.chart{min-width:460px;min-height:300px}
.chart.failed{color:#b00}
figure{display:inline-block;margin:8px;vertical-align:top;max-width:100%}figure img{max-width:min(520px,100%);border:1px solid #ccc}
figcaption{font-size:.85em;color:#555;max-width:520px}
.legend span{display:inline-block;padding:0 6px;margin-right:8px;border-radius:3px;color:#fff}
)css";

const char* const kEmbedScript = R"js(
(function () {
  var charts = document.querySelectorAll('div.chart[data-spec]');
  var done = [];
  charts.forEach(function (div) {
    var spec = JSON.parse(document.getElementById(div.getAttribute('data-spec')).textContent);
    done.push(vegaEmbed(div, spec, {renderer: 'svg', actions: false}).catch(function (err) {
      div.classList.add('failed');
      div.textContent = 'plot failed: ' + err;
    }));
  });
  // Once every plot is drawn: how far the page is wider than the window (0 = it fits).
  Promise.all(done).then(function () {
    var d = document.documentElement;
    document.body.setAttribute('data-overflow-px', String(Math.max(0, d.scrollWidth - d.clientWidth)));
  });
})();
)js";

}  // namespace

const char* EmbedScript() { return kEmbedScript; }

std::map<int, std::string> LibraryObjectNames(const std::filesystem::path& dataset_dir, bool testbed_run) {
  std::map<int, std::string> names;
  if (!testbed_run && !std::filesystem::exists(dataset_dir / "run_identity.json")) return names;
  try {
    for (const ModelEntry& e : ModelLibrary::Default().Entries()) names[e.id] = e.name;
  } catch (const std::exception&) {
    names.clear();  // an unreadable manifest: ids stay unnamed
  }
  return names;
}

std::string ObjectLabel(int obj_id, const std::map<int, std::string>& names) {
  auto it = names.find(obj_id);
  return it == names.end() ? std::to_string(obj_id) : std::to_string(obj_id) + " " + it->second;
}

std::string ReferenceNote(const std::string& clause) {
  return "<div class=\"note reference\" id=\"reference-note\"><b>gt-perturbed: reference detector, not a "
         "pipeline.</b> Its estimates are the ground-truth poses with added noise; " +
         clause + ", not a detection method.</div>\n";
}

std::string NotesHtml(const std::vector<std::string>& notes) {
  if (notes.empty()) return "";
  std::string h = "<h2>Notes</h2>\n<ul id=\"notes\">\n";
  for (const std::string& n : notes) h += "<li>" + Html(n) + "</li>\n";
  return h + "</ul>\n";
}

std::string ReadText(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(file.string() + ": cannot read");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void WriteText(const std::filesystem::path& file, const std::string& text) {
  const fs::path tmp = file.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw std::runtime_error(file.string() + ": cannot open for writing");
    out << text;
    if (!out) throw std::runtime_error(file.string() + ": write failed");
  }
  fs::rename(tmp, file);
}

std::string Html(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

// Script text safe inside <script>: "</script" and "<!--" (which could end or confuse the
// element) get a backslash that JavaScript strings and regular expressions ignore.
std::string ScriptSafeJs(const std::string& s) {
  std::string out;
  out.reserve(s.size() + 16);
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '<' && i + 1 < s.size()) {
      if (s.compare(i, 4, "<!--") == 0) {
        out += "<\\!";
        ++i;
        continue;
      }
      if (s[i + 1] == '/' && i + 8 <= s.size()) {
        std::string tag = s.substr(i + 2, 6);
        for (char& c : tag) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        if (tag == "script") {
          out += "<\\/";
          ++i;
          continue;
        }
      }
    }
    out += s[i];
  }
  return out;
}

// JSON text safe inside <script type="application/json">: every '<' (only possible
// inside strings) as \u003c.
std::string ScriptSafeJson(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    if (c == '<') {
      out += "\\u003c";
    } else {
      out += c;
    }
  }
  return out;
}

std::string Num(double v, int digits) {
  if (!std::isfinite(v)) return v > 0 ? "inf" : (v < 0 ? "-inf" : "nan");
  char buf[64];
  if (v != 0 && std::fabs(v) < std::pow(10.0, -digits)) {
    std::snprintf(buf, sizeof(buf), "%.*g", digits, v);
  } else {
    std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  }
  return buf;
}

ojson BaseSpec(const std::string& title, const ojson& values) {
  ojson spec;
  spec["$schema"] = "https://vega.github.io/schema/vega-lite/v5.json";
  spec["title"] = title;
  spec["width"] = 420;
  spec["height"] = 260;
  spec["data"] = {{"values", values}};
  return spec;
}

ojson Axis(const std::string& field, const std::string& type, const std::string& title) {
  return ojson{{"field", field}, {"type", type}, {"title", title}};
}

// Page head shared by the run and sweep pages: doctype, title, CSS and the inlined scripts.
std::string PageHead(const std::string& title, const VegaScripts& scripts) {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
    << "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
    << "<title>testbed report: " << Html(title) << "</title>\n<style>" << kCss << "</style>\n";
  for (const std::filesystem::path& p : {scripts.vega, scripts.vega_lite, scripts.vega_embed}) {
    h << "<script>/* " << Html(p.parent_path().parent_path().filename().string()) << " (inlined) */\n"
      << ScriptSafeJs(ReadText(p)) << "\n</script>\n";
  }
  return h.str();
}


std::string ChartsHtml(const std::vector<Chart>& charts) {
  std::ostringstream h;
  h << "<div class=\"charts\">\n";
  for (const Chart& c : charts) {
    h << "<div class=\"chart\" id=\"chart-" << c.id << "\" data-spec=\"spec-" << c.id << "\"></div>\n";
  }
  h << "</div>\n";
  for (const Chart& c : charts) {
    h << "<script type=\"application/json\" id=\"spec-" << c.id << "\">" << ScriptSafeJson(c.spec.dump())
      << "</script>\n";
  }
  return h.str();
}

}  // namespace testbed::report_html
