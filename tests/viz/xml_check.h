// Test helper: a minimal XML well-formedness check for the SVG outputs of viz/ (no XML parser is
// a dependency of the project; rsvg-convert is not installed).
#pragma once

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

#include "expcap/viz/line_plot.h"

namespace expcap::viz::testing {

// Minimal well-formedness check: every tag closed in order, attributes quoted, no raw '<' or
// stray '&' in text.
inline bool WellFormedXml(const std::string& xml, std::string* why) {
  std::vector<std::string> stack;
  size_t i = 0;
  bool root_seen = false;
  while (i < xml.size()) {
    if (xml[i] != '<') {
      if (xml[i] == '&') {
        const size_t semi = xml.find(';', i);
        const std::string ent = xml.substr(i, semi == std::string::npos ? 0 : semi - i + 1);
        if (ent != "&amp;" && ent != "&lt;" && ent != "&gt;" && ent != "&quot;" && ent != "&apos;") {
          *why = "bad entity at " + std::to_string(i);
          return false;
        }
      }
      if (stack.empty() && root_seen && !std::isspace(static_cast<unsigned char>(xml[i]))) {
        *why = "text after the root element";
        return false;
      }
      ++i;
      continue;
    }
    const size_t end = xml.find('>', i);
    if (end == std::string::npos) {
      *why = "unclosed tag";
      return false;
    }
    std::string tag = xml.substr(i + 1, end - i - 1);
    i = end + 1;
    if (tag.starts_with("?")) continue;
    if (tag.starts_with("/")) {
      if (stack.empty() || stack.back() != tag.substr(1)) {
        *why = "mismatched </" + tag.substr(1) + ">";
        return false;
      }
      stack.pop_back();
      continue;
    }
    const bool self_closing = tag.ends_with("/");
    if (self_closing) tag.pop_back();
    const std::string name = tag.substr(0, tag.find_first_of(" \n\t"));
    // Quotes must balance inside the tag.
    if (std::count(tag.begin(), tag.end(), '"') % 2 != 0 || tag.find('<') != std::string::npos) {
      *why = "bad attributes in <" + name + ">";
      return false;
    }
    if (stack.empty()) {
      if (root_seen) {
        *why = "two root elements";
        return false;
      }
      root_seen = true;
    }
    if (!self_closing) stack.push_back(name);
  }
  if (!stack.empty()) *why = "unclosed <" + stack.back() + ">";
  return stack.empty() && root_seen;
}

// A <path> of a Cairo SVG: its stroke colour (if stroked), its fill colour (if filled) and the
// number of points its "d" visits (M, L and C end points).
struct SvgPath {
  std::optional<Colour> stroke, fill;
  int points = 0;
  int subpaths = 0;  // M commands
};

// "rgb(r%,g%,b%)" after `key` in a style attribute, as 8-bit colour.
inline std::optional<Colour> StyleColour(const std::string& style, const std::string& key) {
  const size_t k = style.find(key + ":rgb(");
  if (k == std::string::npos) return std::nullopt;
  double r = 0, g = 0, b = 0;
  if (std::sscanf(style.c_str() + k + key.size() + 5, "%lf%%,%lf%%,%lf%%", &r, &g, &b) != 3) {
    return std::nullopt;
  }
  auto to8 = [](double pct) { return static_cast<uint8_t>(pct * 2.55 + 0.5); };
  return Colour{to8(r), to8(g), to8(b)};
}

inline std::vector<SvgPath> SvgPaths(const std::string& svg) {
  std::vector<SvgPath> out;
  size_t pos = 0;
  while ((pos = svg.find("<path ", pos)) != std::string::npos) {
    const size_t end = svg.find("/>", pos);
    const std::string tag = svg.substr(pos, end - pos);
    pos = end;
    SvgPath p;
    const size_t st = tag.find("style=\"");
    const std::string style = st == std::string::npos ? "" : tag.substr(st + 7, tag.find('"', st + 7) - st - 7);
    if (style.find("stroke:none") == std::string::npos) p.stroke = StyleColour(style, "stroke");
    if (style.find("fill:none") == std::string::npos) p.fill = StyleColour(style, "fill");
    const size_t d = tag.find(" d=\"");
    if (d != std::string::npos) {
      const std::string path = tag.substr(d + 4, tag.find('"', d + 4) - d - 4);
      for (size_t i = 0; i < path.size(); ++i) {
        const char ch = path[i];
        if (ch == 'M' || ch == 'L' || ch == 'C') ++p.points;
        // Cairo follows a close ("Z") with a move to the sub-path's start: not a new sub-path.
        if (ch == 'M' && !(i >= 2 && path[i - 2] == 'Z')) ++p.subpaths;
        if (ch == 'M' && i >= 2 && path[i - 2] == 'Z') --p.points;
      }
    }
    out.push_back(p);
  }
  return out;
}

inline bool SameColour(Colour a, Colour b, int tol = 2) {
  return std::abs(a.r - b.r) <= tol && std::abs(a.g - b.g) <= tol && std::abs(a.b - b.b) <= tol;
}

}  // namespace expcap::viz::testing
