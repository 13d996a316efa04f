// OUT/summary.json and OUT/summary.html: what every item of a batch did. The page references the
// items' plots and apex frames by relative paths inside OUT/, so it opens offline, from any copy
// of the folder, with no script and no network.
#include <cctype>
#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include "expcap/base/atomic_file.h"
#include "expcap/batch/batch.h"
#include "item_json.h"

namespace expcap::batch {
namespace {

using json = nlohmann::ordered_json;

std::string Html(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

// A relative path as an href: each byte outside the unreserved set percent-encoded.
std::string Href(const std::string& relative) {
  std::string out;
  char buf[4];
  for (unsigned char c : relative) {
    if (std::isalnum(c) || c == '/' || c == '.' || c == '_' || c == '-' || c == '~') {
      out += static_cast<char>(c);
    } else {
      std::snprintf(buf, sizeof(buf), "%%%02X", c);
      out += buf;
    }
  }
  return out;
}

std::string Fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

}  // namespace

void WriteSummaryJson(const BatchSummary& s, const std::filesystem::path& path) {
  json j;
  j["format"] = "expcap-batch-summary";
  j["version"] = 1;
  j["items_total"] = s.items.size();
  j["done"] = s.done;
  j["skipped"] = s.skipped;
  j["failed"] = s.failed;
  j["jobs"] = s.jobs;
  j["threads_per_item"] = s.threads_per_item;
  j["shard"] = std::to_string(s.shard.index) + "/" + std::to_string(s.shard.count);
  j["seconds"] = s.seconds;
  j["items"] = json::array();
  for (const ItemResult& r : s.items) j["items"].push_back(ItemResultJson(r));
  WriteFileAtomically(path, j.dump(2) + "\n");
}

void WriteSummaryHtml(const BatchSummary& s, const std::filesystem::path& path) {
  std::string h;
  h += "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
       "<title>expcap batch summary</title>\n<style>\n"
       "body{font-family:sans-serif;margin:1.5em;color:#222}\n"
       "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:4px 8px;"
       "vertical-align:top;text-align:left}\n"
       ".done{background:#e8f6e8}.skipped{background:#eef2fa}.failed{background:#fbe4e4}\n"
       "img{max-width:360px;max-height:270px}\n.err{color:#a00;font-family:monospace}\n"
       "</style></head><body>\n";
  h += "<h1>expcap batch</h1>\n<p>" + std::to_string(s.items.size()) + " items: " +
       std::to_string(s.done) + " done, " + std::to_string(s.skipped) + " skipped (unchanged), " +
       std::to_string(s.failed) + " failed; " + std::to_string(s.jobs) + " at a time";
  if (s.shard.count > 1) {
    h += ", shard " + std::to_string(s.shard.index) + "/" + std::to_string(s.shard.count);
  }
  h += "; " + Fixed(s.seconds, 1) + " s.</p>\n";
  h += "<table>\n<tr><th>item</th><th>status</th><th>frames</th><th>tracked</th>"
       "<th>confidence</th><th>segment (apex)</th><th>time</th><th>motion and segments</th>"
       "<th>apex frame</th></tr>\n";
  for (const ItemResult& r : s.items) {
    const std::string status = ItemStatusName(r.status);
    h += "<tr class=\"" + status + "\"><td><b>" + Html(r.item.person) + "</b> / " +
         Html(r.item.expression) + "<br><small>" + Html(r.item.video.filename().string()) +
         " (line " + std::to_string(r.item.line) + ")</small></td>";
    h += "<td>" + status;
    if (r.status == ItemStatus::kFailed) {
      h += "<br><span class=\"err\">" + Html(r.failed_step) + ": " + Html(r.error) + "</span>";
    }
    if (r.entry_id >= 0) h += "<br><small>entry " + std::to_string(r.entry_id) + "</small>";
    h += "</td>";
    h += "<td>" + std::to_string(r.frames) + "</td><td>" + Fixed(100 * r.valid_fraction, 1) +
         " %</td><td>" + Fixed(r.mean_confidence, 3) + "</td><td>";
    if (r.segment) {
      h += std::to_string(r.segment->first) + ".." + std::to_string(r.segment->second) + " (" +
           std::to_string(r.apex_frame) + ")";
    }
    const double t = r.status == ItemStatus::kSkipped ? r.original_seconds : r.seconds;
    h += "</td><td>" + Fixed(t, 1) + " s" +
         (r.status == ItemStatus::kSkipped ? "<br><small>(earlier run)</small>" : "") + "</td>";
    h += "<td>";
    if (!r.plot.empty() && r.status != ItemStatus::kFailed) {
      h += "<a href=\"" + Href(r.plot) + "\"><img src=\"" + Href(r.plot) + "\" alt=\"plot\"></a>";
    }
    h += "</td><td>";
    if (!r.thumbnail.empty() && r.status != ItemStatus::kFailed) {
      h += "<a href=\"" + Href(r.thumbnail) + "\"><img src=\"" + Href(r.thumbnail) +
           "\" alt=\"apex frame\"></a>";
      if (!r.overlay.empty()) h += "<br><a href=\"" + Href(r.overlay) + "\">overlay video</a>";
    }
    h += "</td></tr>\n";
  }
  h += "</table>\n<p><a href=\"" +
       Href(path.filename().replace_extension(".json").string()) +
       "\">the same as JSON</a></p>\n</body></html>\n";
  WriteFileAtomically(path, h);
}

}  // namespace expcap::batch
