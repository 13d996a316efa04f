// expcap library add|list|show|average|export|import|remove|merge --db LIB.sqlite ...: the expression
// library of paper 6.2 / 6.3 (library/include/expcap/library/library.h).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "commands.h"
#include "expcap/averaging/average.h"
#include "expcap/averaging/expression.h"
#include "expcap/base/error.h"
#include "expcap/capture/image_folder_source.h"
#include "expcap/library/exchange.h"
#include "expcap/library/ingest.h"
#include "expcap/library/library.h"
#include "expcap/library/merge.h"
#include "expcap/normalize/canonical.h"
#include "expcap/normalize/motion.h"
#include "progress_bar.h"

namespace expcap::cli {
namespace {

struct LibraryArgs {
  std::string db;
  std::string expression_file;  // average / show --average: write the average here (-o)
  // add
  std::string expression, person, file, frames, neutral = "first", normalize = "triangle", video;
  // list
  // show / remove
  int64_t id = -1;
  std::string average_name;
  // average
  int num_frames = 21;
  std::string align = "linear";
  // export / import
  std::string format = "json", output, input;
  bool json = false;
  bool no_autorotate = false;
  // merge
  std::vector<std::string> merge_inputs;
  std::string into;
};

library::LibraryOptions OpenOptions(bool create) {
  library::LibraryOptions o;
  o.create_if_missing = create;
  return o;
}

// "A:B" source frame indices, inclusive.
std::pair<int64_t, int64_t> ParseRange(const std::string& text) {
  const auto colon = text.find(':');
  Require(colon != std::string::npos, "--frames: expected A:B (source frame indices), got '" + text + "'");
  try {
    size_t used_a = 0, used_b = 0;
    const std::string a = text.substr(0, colon), b = text.substr(colon + 1);
    const long long first = std::stoll(a, &used_a), last = std::stoll(b, &used_b);
    Require(used_a == a.size() && used_b == b.size(), "");
    return {first, last};
  } catch (const std::exception&) {
    throw Error("--frames: expected A:B with integers, got '" + text + "'");
  }
}

void RunAdd(const LibraryArgs& args, const GlobalFlags& flags) {
  library::IngestOptions o;
  o.expression = args.expression;
  o.person = args.person;
  if (!args.frames.empty()) o.frames = ParseRange(args.frames);
  const auto method = normalize::MethodFromName(args.normalize);
  Require(method.has_value(), "--normalize: unknown method '" + args.normalize +
                                  "' (triangle, similarity, robust-similarity, affine)");
  o.motion.normalize.method = *method;
  if (args.neutral == "first") {
    o.motion.neutral.rule = normalize::NeutralRule::kFirstFrame;
  } else if (args.neutral == "auto") {
    o.motion.neutral.rule = normalize::NeutralRule::kAuto;
  } else {
    try {
      size_t used = 0;
      o.motion.neutral.frame = std::stoll(args.neutral, &used);
      Require(used == args.neutral.size(), "");
    } catch (const std::exception&) {
      throw Error("--neutral: expected a source frame index, 'first' or 'auto', got '" +
                  args.neutral + "'");
    }
    o.motion.neutral.rule = normalize::NeutralRule::kFrame;
  }
  if (!args.video.empty()) {
    // What the capture library reads from the video: its rate and size, for the provenance.
    capture::VideoReaderOptions video;
    video.autorotate = !args.no_autorotate;
    const capture::SourceInfo info = capture::OpenFrameSource(args.video, video)->info();
    o.video = library::IngestOptions::Recording{args.video, info.fps, info.width, info.height};
  }
  o.Check();
  library::Entry entry;
  {
    ProgressBar bar("normalise", flags.quiet);
    entry = library::EntryFromFile(args.file, o, bar.AsCallback());
  }
  library::Library lib(args.db, OpenOptions(true));
  const int64_t id = lib.Add(entry);
  std::printf("added entry %lld: '%s' of person '%s', %d frames (source frames %lld..%lld, apex %lld, "
              "neutral %lld)\n",
              static_cast<long long>(id), entry.expression.c_str(), entry.person.c_str(),
              entry.num_frames(), static_cast<long long>(entry.provenance.first_frame),
              static_cast<long long>(entry.provenance.last_frame),
              static_cast<long long>(entry.provenance.apex_frame),
              static_cast<long long>(entry.provenance.neutral_frame));
}

void RunList(const LibraryArgs& args) {
  library::Library lib(args.db, OpenOptions(false));
  const auto entries = lib.List(args.expression, args.person);
  const auto averages = lib.Averages();
  if (args.json) {
    nlohmann::ordered_json out;
    out["entries"] = nlohmann::json::array();
    for (const auto& s : entries) {
      out["entries"].push_back({{"id", s.id}, {"expression", s.expression}, {"person", s.person},
                                {"frames", s.num_frames}, {"duration", s.duration_s},
                                {"peak", s.peak_displacement}, {"input", s.input},
                                {"created_at", s.created_at}});
    }
    out["averages"] = nlohmann::json::array();
    for (const auto& a : averages) {
      out["averages"].push_back({{"name", a.expression.name}, {"frames", a.expression.num_frames()},
                                 {"contributors", a.expression.contributors.size()},
                                 {"alignment", a.expression.alignment}, {"created_at", a.created_at}});
    }
    PrintJson(out);
    return;
  }
  std::printf("%6s  %-14s %-12s %6s %8s %8s  %-20s  %s\n", "id", "expression", "person", "frames",
              "dur(s)", "peak", "added (UTC)", "input");
  for (const auto& s : entries) {
    std::printf("%6lld  %-14s %-12s %6d %8.2f %8.3f  %-20s  %s\n", static_cast<long long>(s.id),
                s.expression.c_str(), s.person.c_str(), s.num_frames, s.duration_s,
                s.peak_displacement, s.created_at.c_str(), s.input.c_str());
  }
  std::printf("%zu entr%s", entries.size(), entries.size() == 1 ? "y" : "ies");
  std::printf("; averages:%s", averages.empty() ? " none" : "");
  for (const auto& a : averages) {
    std::printf(" %s (%zu people, %d frames, %s)", a.expression.name.c_str(),
                a.expression.contributors.size(), a.expression.num_frames(),
                a.expression.alignment.c_str());
  }
  std::printf("\n");
}

double Rms(const landmarks::Shape& d) {
  double s = 0;
  for (int i = 0; i < landmarks::kNumPoints; ++i) s += d[i].squaredNorm();
  return std::sqrt(s / landmarks::kNumPoints);
}

void PrintContributor(const averaging::Contributor& c, const std::optional<int64_t>& id) {
  std::printf("  - person %s, entry %s: frames %lld..%lld (apex %lld), normalisation %s\n",
              c.person.c_str(), id ? std::to_string(*id).c_str() : "(removed)",
              static_cast<long long>(c.first_frame), static_cast<long long>(c.last_frame),
              static_cast<long long>(c.apex_frame), c.normalization.c_str());
  std::printf("      video %s (sha256 %s)\n", c.video.empty() ? "(unknown)" : c.video.c_str(),
              c.video_sha256.empty() ? "unknown" : c.video_sha256.c_str());
  std::printf("      track %s (sha256 %s), tracker %s\n", c.track.c_str(),
              c.track_sha256.empty() ? "unknown" : c.track_sha256.c_str(),
              c.tracker.empty() ? "(unknown)" : c.tracker.c_str());
  if (!c.tracker_settings.empty()) std::printf("      tracker settings %s\n", c.tracker_settings.c_str());
}

void RunShow(const LibraryArgs& args) {
  library::Library lib(args.db, OpenOptions(false));
  if (!args.average_name.empty()) {
    const auto a = lib.GetAverage(args.average_name);
    Require(a.has_value(), args.db + ": no average of expression '" + args.average_name +
                               "' (build it with `expcap library average`)");
    const averaging::Expression& x = a->expression;
    if (!args.expression_file.empty()) {
      averaging::WriteExpressionJson(x, args.expression_file);
      std::printf("wrote the average of '%s' to %s\n", x.name.c_str(), args.expression_file.c_str());
    }
    double peak = 0;
    for (const auto& d : x.mean_displacement) peak = std::max(peak, Rms(d));
    std::printf("average '%s': %d frames at %.3f fps, apex frame %d, peak RMS displacement %.4f "
                "canonical units (~IOD)\n",
                x.name.c_str(), x.num_frames(), x.fps, x.apex_index, peak);
    std::printf("alignment %s, built %s by %s\nsettings %s\n%zu contributors:\n",
                x.alignment.c_str(), a->created_at.c_str(), x.generator.c_str(),
                x.settings_json.c_str(), x.contributors.size());
    for (size_t k = 0; k < x.contributors.size(); ++k) PrintContributor(x.contributors[k], a->entry_ids[k]);
    return;
  }
  Require(args.id >= 0, "show: give an entry ID or --average NAME");
  const library::Entry e = lib.Get(args.id);
  const library::EntryProvenance& p = e.provenance;
  double peak = 0;
  for (const auto& d : e.displacement) peak = std::max(peak, Rms(d));
  std::printf("entry %lld: '%s' of person '%s'\n", static_cast<long long>(e.id), e.expression.c_str(),
              e.person.c_str());
  std::printf("  %d frames, %.3f s at %.3f fps; apex at stored frame %d; peak RMS displacement "
              "%.4f canonical units (~IOD)\n",
              e.num_frames(), e.timestamps_s.back() - e.timestamps_s.front(), e.fps, e.apex_index, peak);
  std::printf("  segment: source frames %lld..%lld, apex %lld, neutral frame %lld (rule %s)\n",
              static_cast<long long>(p.first_frame), static_cast<long long>(p.last_frame),
              static_cast<long long>(p.apex_frame), static_cast<long long>(p.neutral_frame),
              p.neutral_rule.c_str());
  std::printf("  normalisation: %s %s\n", p.normalization.c_str(), p.normalization_json.c_str());
  std::printf("  input: %s (%s, sha256 %s)\n", p.input.c_str(), p.input_kind.c_str(), p.input_sha256.c_str());
  std::printf("  track: %s (sha256 %s)\n", p.track.c_str(), p.track_sha256.empty() ? "unknown" : p.track_sha256.c_str());
  if (p.video.empty()) {
    std::printf("  video: (unknown)\n");
  } else {
    std::printf("  video: %s (sha256 %s), %dx%d at %.3f fps\n", p.video.c_str(),
                p.video_sha256.empty() ? "unknown" : p.video_sha256.c_str(), p.video_width,
                p.video_height, p.video_fps);
  }
  std::printf("  tracker: %s %s\n", p.tracker.empty() ? "(unknown)" : p.tracker.c_str(),
              p.tracker_settings.c_str());
  std::printf("  added %s by %s\n", p.created_at.c_str(), p.expcap_version.c_str());
}

void RunAverage(const LibraryArgs& args, const GlobalFlags& flags) {
  averaging::AverageOptions o;
  o.num_frames = args.num_frames;
  const auto align = averaging::TimeAlignmentFromName(args.align);
  Require(align.has_value(), "--align: unknown alignment '" + args.align + "' (linear, dtw, none)");
  o.alignment = *align;
  o.Check();
  library::Library lib(args.db, OpenOptions(false));
  ProgressBar bar("average", flags.quiet);
  const library::StoredAverage a = library::BuildAverage(lib, args.expression, o, bar.AsCallback());
  bar.Finish();
  std::printf("average '%s': %zu contributors, %d frames, alignment %s\n", a.expression.name.c_str(),
              a.expression.contributors.size(), a.expression.num_frames(), a.expression.alignment.c_str());
  if (!args.expression_file.empty()) {
    averaging::WriteExpressionJson(a.expression, args.expression_file);
    std::printf("wrote it to %s (expcap plot draws it)\n", args.expression_file.c_str());
  }
}

void RunExport(const LibraryArgs& args) {
  library::ExchangeFormat format;
  if (args.format == "json") {
    format = library::ExchangeFormat::kJson;
  } else if (args.format == "csv") {
    format = library::ExchangeFormat::kCsv;
  } else {
    throw Error("--format: expected json or csv, got '" + args.format + "'");
  }
  RequireNotAnInput(args.output, args.db, "--output", "library (--db)");
  library::Library lib(args.db, OpenOptions(false));
  const library::LibraryContent c = lib.ReadAll();
  library::ExportContent(c, format, args.output);
  std::printf("exported %zu entries, %zu averages, %zu people to %s\n", c.entries.size(),
              c.averages.size(), c.people.size(), args.output.c_str());
}

void RunImport(const LibraryArgs& args) {
  // Read and validate everything before the library is touched.
  const library::LibraryContent c = library::ImportContent(args.input);
  library::Library lib(args.db, OpenOptions(true));
  const auto ids = lib.Merge(c);
  size_t renumbered = 0;
  for (const auto& [from, to] : ids) renumbered += from != to;
  std::printf("imported %zu entries (%zu renumbered), %zu averages, %zu people into %s\n",
              c.entries.size(), renumbered, c.averages.size(), c.people.size(), args.db.c_str());
}

void RunRemove(const LibraryArgs& args) {
  library::Library lib(args.db, OpenOptions(false));
  if (!args.average_name.empty()) {
    lib.RemoveAverage(args.average_name);
    std::printf("removed the average of '%s'\n", args.average_name.c_str());
    return;
  }
  Require(args.id >= 0, "remove: give an entry ID or --average NAME");
  lib.Remove(args.id);
  std::printf("removed entry %lld\n", static_cast<long long>(args.id));
}

// library merge A.sqlite B.sqlite ... --into LIB.sqlite (library/merge.h).
void RunMerge(const LibraryArgs& args) {
  RequireOutputFolder(args.into, "--into");
  std::vector<std::filesystem::path> inputs(args.merge_inputs.begin(), args.merge_inputs.end());
  for (const auto& in : inputs) RequireNotAnInput(args.into, in, "--into", "input library");
  const library::MergeReport r = library::MergeLibraries(inputs, args.into);
  std::printf("merged %zu libraries into %s: %d entries added, %d already held (kept once), %d "
              "averages added, %d already held, %zu conflicts\n",
              inputs.size(), args.into.c_str(), r.entries_added, r.entries_duplicate,
              r.averages_added, r.averages_duplicate, r.conflicts.size());
  for (const auto& c : r.conflicts) {
    std::printf("  conflict in %s: %s\n", c.input.string().c_str(), c.what.c_str());
  }
  if (!r.conflicts.empty()) {
    throw Error(std::to_string(r.conflicts.size()) + " conflicts (listed above): " + args.into +
                " kept its own values for them; everything else was merged");
  }
}

CLI::App* Sub(CLI::App* library, const char* name, const char* help, LibraryArgs& args) {
  CLI::App* sub = library->add_subcommand(name, help);
  sub->add_option("--db", args.db, "Library file (SQLite)")->required();
  return sub;
}

}  // namespace

void RegisterLibrary(CLI::App& app, const GlobalFlags& flags) {
  auto args = std::make_shared<LibraryArgs>();
  CLI::App* library = app.add_subcommand("library", "The expression library: add, list, show, "
                                                    "average, export, import, remove, merge");
  library->require_subcommand(1);

  CLI::App* add = Sub(library, "add", "Add one person's expression from a track or motion file", *args);
  add->add_option("--expression", args->expression, "Expression name, e.g. happiness")->required();
  add->add_option("--person", args->person, "Person id")->required();
  add->add_option("FILE", args->file, "Track (.csv/.json/.pts) or motion file (.json)")->required();
  add->add_option("--frames", args->frames, "Source frames A:B of the expression (inclusive)");
  add->add_option("--neutral", args->neutral, "Neutral frame: a source frame index, 'first' or 'auto'")
      ->capture_default_str();
  add->add_option("--video", args->video,
                  "The recorded video the points came from, when FILE does not name it");
  add->add_flag("--no-autorotate", args->no_autorotate,
                "The --video size as stored, not turned upright by its display rotation (use "
                "when the track was made with --no-autorotate)");
  add->add_option("--normalize", args->normalize,
                  "Normalisation: triangle, similarity, robust-similarity, affine")
      ->capture_default_str();
  add->callback([args, &flags] { RunAdd(*args, flags); });

  CLI::App* list = Sub(library, "list", "Table of the entries and averages", *args);
  list->add_option("--expression", args->expression, "Only this expression");
  list->add_option("--person", args->person, "Only this person");
  list->add_flag("--json", args->json, "As JSON");
  list->callback([args] { RunList(*args); });

  CLI::App* show = Sub(library, "show", "What an entry or average holds and where it came from", *args);
  show->add_option("ID", args->id, "Entry id (see list)");
  show->add_option("--average", args->average_name, "Show the average of this expression instead");
  show->add_option("-o,--output", args->expression_file,
                   "With --average: also write it as an expression file (.json) for expcap plot");
  show->callback([args] { RunShow(*args); });

  CLI::App* average = Sub(library, "average", "Build or rebuild an expression's average", *args);
  average->add_option("--expression", args->expression, "Expression name")->required();
  average->add_option("--frames", args->num_frames, "Frames of the average")->capture_default_str();
  average->add_option("--align", args->align, "Time alignment: linear, dtw (or none)")->capture_default_str();
  average->add_option("-o,--output", args->expression_file,
                      "Also write the average as an expression file (.json) for expcap plot");
  average->callback([args, &flags] { RunAverage(*args, flags); });

  CLI::App* exp = Sub(library, "export", "Write the library as JSON (one file) or CSV (a folder)", *args);
  exp->add_option("--format", args->format, "json or csv")->capture_default_str();
  exp->add_option("-o,--output", args->output, "Output file (json) or folder (csv)")->required();
  exp->callback([args] { RunExport(*args); });

  CLI::App* merge = library->add_subcommand(
      "merge", "Merge libraries (e.g. a batch's shards) into one: the same recording with the "
               "same settings is kept once, conflicts are reported and not overwritten");
  merge->add_option("LIBRARIES", args->merge_inputs, "Libraries to merge (SQLite)")->required();
  merge->add_option("--into", args->into, "Library to merge into (created if missing)")
      ->required();
  merge->callback([args] { RunMerge(*args); });

  CLI::App* imp = Sub(library, "import", "Add an exported library (JSON file or CSV folder)", *args);
  imp->add_option("PATH", args->input, "Exported JSON file or CSV folder")->required();
  imp->callback([args] { RunImport(*args); });

  CLI::App* remove = Sub(library, "remove", "Remove an entry (or --average NAME)", *args);
  remove->add_option("ID", args->id, "Entry id");
  remove->add_option("--average", args->average_name, "Remove this expression's average instead");
  remove->callback([args] { RunRemove(*args); });
}

}  // namespace expcap::cli
