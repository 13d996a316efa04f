# Batch processing of many recordings (issue 11): manifest, shards, resumable items run in worker
# processes of the expcap program, summary page. Sits above library/ (it fills one) and below cli/.
expcap_add_library(batch
  SRCS src/manifest.cc src/batch.cc src/summary.cc src/process.cc
       src/item_json.cc
  PUBLIC_LINK expcap::base
  PRIVATE_LINK expcap::library expcap::capture expcap::landmarks expcap::viz expcap_opencv
               nlohmann_json::nlohmann_json)
