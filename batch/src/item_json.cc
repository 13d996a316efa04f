#include "item_json.h"

namespace expcap::batch {
namespace {

using json = nlohmann::ordered_json;

json Range(const std::optional<std::pair<int64_t, int64_t>>& r) {
  return r ? json::array({r->first, r->second}) : json();
}

std::optional<std::pair<int64_t, int64_t>> RangeFrom(const json& j) {
  if (j.is_null()) return std::nullopt;
  return std::make_pair(j.at(0).get<int64_t>(), j.at(1).get<int64_t>());
}

ItemStatus StatusFrom(const std::string& name) {
  for (ItemStatus s : {ItemStatus::kDone, ItemStatus::kSkipped, ItemStatus::kFailed}) {
    if (name == ItemStatusName(s)) return s;
  }
  return ItemStatus::kFailed;
}

}  // namespace

json ItemResultJson(const ItemResult& r) {
  json i;
  i["line"] = r.item.line;
  i["video"] = r.item.video.string();
  i["person"] = r.item.person;
  i["expression"] = r.item.expression;
  i["status"] = ItemStatusName(r.status);
  i["error"] = r.error;
  i["failed_step"] = r.failed_step;
  i["steps_run"] = r.steps_run;
  i["key"] = r.key;
  i["frames"] = r.frames;
  i["valid_fraction"] = r.valid_fraction;
  i["mean_confidence"] = r.mean_confidence;
  i["segment"] = Range(r.segment);
  i["apex_frame"] = r.apex_frame;
  i["entry_id"] = r.entry_id;
  i["seconds"] = r.seconds;
  i["original_seconds"] = r.original_seconds;
  i["outputs"] = {{"track_json", r.track_json}, {"track_csv", r.track_csv},
                  {"motion", r.motion},         {"segments", r.segments_json},
                  {"plot", r.plot},             {"apex_frame", r.thumbnail},
                  {"overlay", r.overlay},       {"log", r.log}};
  return i;
}

ItemResult ItemResultFromJson(const json& j, const ManifestItem& item) {
  ItemResult r;
  r.item = item;
  r.status = StatusFrom(j.at("status").get<std::string>());
  r.error = j.at("error").get<std::string>();
  r.failed_step = j.at("failed_step").get<std::string>();
  r.steps_run = j.at("steps_run").get<std::vector<std::string>>();
  r.key = j.at("key").get<std::string>();
  r.frames = j.at("frames").get<int64_t>();
  r.valid_fraction = j.at("valid_fraction").get<double>();
  r.mean_confidence = j.at("mean_confidence").get<double>();
  r.segment = RangeFrom(j.at("segment"));
  r.apex_frame = j.at("apex_frame").get<int64_t>();
  r.entry_id = j.at("entry_id").get<int64_t>();
  r.seconds = j.at("seconds").get<double>();
  r.original_seconds = j.at("original_seconds").get<double>();
  const json& o = j.at("outputs");
  r.track_json = o.at("track_json").get<std::string>();
  r.track_csv = o.at("track_csv").get<std::string>();
  r.motion = o.at("motion").get<std::string>();
  r.segments_json = o.at("segments").get<std::string>();
  r.plot = o.at("plot").get<std::string>();
  r.thumbnail = o.at("apex_frame").get<std::string>();
  r.overlay = o.at("overlay").get<std::string>();
  r.log = o.at("log").get<std::string>();
  return r;
}

json ItemRequestJson(const ManifestItem& item, const BatchOptions& o) {
  json j;
  j["item"] = {{"line", item.line},
               {"video", item.video.string()},
               {"person", item.person},
               {"expression", item.expression},
               {"init", item.init ? json(item.init->string()) : json()},
               {"neutral", item.neutral},
               {"frames", Range(item.frames)},
               {"tracker_options", item.tracker_options}};
  j["options"] = {{"program", o.program.string()},
                  {"program_version", o.program_version},
                  {"db", o.db.string()},
                  {"out", o.out.string()},
                  {"jobs", o.jobs},
                  {"overlay", o.overlay},
                  {"autorotate", o.autorotate},
                  {"threads_per_item", o.threads_per_item}};
  return j;
}

ManifestItem ItemFromRequestJson(const json& j) {
  const json& i = j.at("item");
  ManifestItem item;
  item.line = i.at("line").get<int>();
  item.video = i.at("video").get<std::string>();
  item.person = i.at("person").get<std::string>();
  item.expression = i.at("expression").get<std::string>();
  if (!i.at("init").is_null()) item.init = i.at("init").get<std::string>();
  item.neutral = i.at("neutral").get<std::string>();
  item.frames = RangeFrom(i.at("frames"));
  item.tracker_options = i.at("tracker_options").get<std::vector<std::string>>();
  return item;
}

BatchOptions OptionsFromRequestJson(const json& j) {
  const json& i = j.at("options");
  BatchOptions o;
  o.program = i.at("program").get<std::string>();
  o.program_version = i.at("program_version").get<std::string>();
  o.db = i.at("db").get<std::string>();
  o.out = i.at("out").get<std::string>();
  o.jobs = i.at("jobs").get<int>();
  o.overlay = i.at("overlay").get<bool>();
  o.autorotate = i.at("autorotate").get<bool>();
  o.threads_per_item = i.at("threads_per_item").get<int>();
  o.Check();
  return o;
}

}  // namespace expcap::batch
