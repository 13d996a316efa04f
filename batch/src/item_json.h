// Private to batch/: an item's result as JSON (one entry of OUT/summary.json's "items", and what a
// worker process sends back), and the request a worker gets (the manifest row and the options).
#pragma once

#include <nlohmann/json.hpp>

#include "expcap/batch/batch.h"
#include "expcap/batch/manifest.h"

namespace expcap::batch {

nlohmann::ordered_json ItemResultJson(const ItemResult& r);
// The inverse of ItemResultJson for the item `item` (not itself read back: the batch has it).
// Throws nlohmann::json::exception when a field is missing.
ItemResult ItemResultFromJson(const nlohmann::ordered_json& j, const ManifestItem& item);

nlohmann::ordered_json ItemRequestJson(const ManifestItem& item, const BatchOptions& o);
ManifestItem ItemFromRequestJson(const nlohmann::ordered_json& j);
BatchOptions OptionsFromRequestJson(const nlohmann::ordered_json& j);

}  // namespace expcap::batch
