// Exact comparison of library values (every field, bit for bit for numbers).
#pragma once

#include <gtest/gtest.h>

#include "expcap/library/library.h"

namespace expcap::library::testing {

inline void ExpectShapesIdentical(const landmarks::Shape& a, const landmarks::Shape& b,
                                  const std::string& what) {
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    ASSERT_EQ(a[i].x(), b[i].x()) << what << " point " << i;
    ASSERT_EQ(a[i].y(), b[i].y()) << what << " point " << i;
  }
}

inline void ExpectProvenanceEqual(const EntryProvenance& a, const EntryProvenance& b) {
  EXPECT_EQ(a.video, b.video);
  EXPECT_EQ(a.video_sha256, b.video_sha256);
  EXPECT_EQ(a.video_fps, b.video_fps);
  EXPECT_EQ(a.video_width, b.video_width);
  EXPECT_EQ(a.video_height, b.video_height);
  EXPECT_EQ(a.track, b.track);
  EXPECT_EQ(a.track_sha256, b.track_sha256);
  EXPECT_EQ(a.tracker, b.tracker);
  EXPECT_EQ(a.tracker_settings, b.tracker_settings);
  EXPECT_EQ(a.input, b.input);
  EXPECT_EQ(a.input_sha256, b.input_sha256);
  EXPECT_EQ(a.input_kind, b.input_kind);
  EXPECT_EQ(a.first_frame, b.first_frame);
  EXPECT_EQ(a.apex_frame, b.apex_frame);
  EXPECT_EQ(a.last_frame, b.last_frame);
  EXPECT_EQ(a.neutral_frame, b.neutral_frame);
  EXPECT_EQ(a.normalization, b.normalization);
  EXPECT_EQ(a.normalization_json, b.normalization_json);
  EXPECT_EQ(a.neutral_rule, b.neutral_rule);
  EXPECT_EQ(a.expcap_version, b.expcap_version);
  EXPECT_EQ(a.created_at, b.created_at);
}

// `check_id`: also the id (false when comparing an entry before it was stored).
inline void ExpectEntriesEqual(const Entry& a, const Entry& b, bool check_id = true) {
  if (check_id) {
    EXPECT_EQ(a.id, b.id);
  }
  EXPECT_EQ(a.expression, b.expression);
  EXPECT_EQ(a.person, b.person);
  EXPECT_EQ(a.fps, b.fps);
  EXPECT_EQ(a.apex_index, b.apex_index);
  EXPECT_EQ(a.frame_indices, b.frame_indices);
  EXPECT_EQ(a.timestamps_s, b.timestamps_s);
  ExpectShapesIdentical(a.neutral_in_canonical, b.neutral_in_canonical, "neutral");
  ASSERT_EQ(a.displacement.size(), b.displacement.size());
  for (size_t k = 0; k < a.displacement.size(); ++k) {
    ExpectShapesIdentical(a.displacement[k], b.displacement[k], "frame " + std::to_string(k));
  }
  ExpectProvenanceEqual(a.provenance, b.provenance);
}

inline void ExpectContributorsEqual(const averaging::Contributor& a, const averaging::Contributor& b) {
  EXPECT_EQ(a.person, b.person);
  EXPECT_EQ(a.video, b.video);
  EXPECT_EQ(a.video_sha256, b.video_sha256);
  EXPECT_EQ(a.track, b.track);
  EXPECT_EQ(a.track_sha256, b.track_sha256);
  EXPECT_EQ(a.motion, b.motion);
  EXPECT_EQ(a.first_frame, b.first_frame);
  EXPECT_EQ(a.apex_frame, b.apex_frame);
  EXPECT_EQ(a.last_frame, b.last_frame);
  EXPECT_EQ(a.normalization, b.normalization);
  EXPECT_EQ(a.tracker_settings, b.tracker_settings);
  EXPECT_EQ(a.tracker, b.tracker);
}

inline void ExpectAveragesEqual(const StoredAverage& a, const StoredAverage& b, bool check_ids = true) {
  const averaging::Expression& x = a.expression;
  const averaging::Expression& y = b.expression;
  EXPECT_EQ(x.name, y.name);
  EXPECT_EQ(x.fps, y.fps);
  EXPECT_EQ(x.apex_index, y.apex_index);
  EXPECT_EQ(x.alignment, y.alignment);
  EXPECT_EQ(x.generator, y.generator);
  EXPECT_EQ(x.settings_json, y.settings_json);
  EXPECT_EQ(a.created_at, b.created_at);
  if (check_ids) {
    EXPECT_EQ(a.entry_ids, b.entry_ids);
  }
  ExpectShapesIdentical(x.neutral_in_canonical, y.neutral_in_canonical, "average neutral");
  ASSERT_EQ(x.num_frames(), y.num_frames());
  for (int k = 0; k < x.num_frames(); ++k) {
    ExpectShapesIdentical(x.mean_displacement[static_cast<size_t>(k)], y.mean_displacement[static_cast<size_t>(k)], "mean");
    ExpectShapesIdentical(x.stddev_displacement[static_cast<size_t>(k)], y.stddev_displacement[static_cast<size_t>(k)], "std");
  }
  ASSERT_EQ(x.contributors.size(), y.contributors.size());
  for (size_t k = 0; k < x.contributors.size(); ++k) ExpectContributorsEqual(x.contributors[k], y.contributors[k]);
}

inline void ExpectContentEqual(const LibraryContent& a, const LibraryContent& b) {
  EXPECT_EQ(a.schema_version, b.schema_version);
  ASSERT_EQ(a.people.size(), b.people.size());
  for (size_t k = 0; k < a.people.size(); ++k) {
    EXPECT_EQ(a.people[k].id, b.people[k].id);
    EXPECT_EQ(a.people[k].notes, b.people[k].notes);
    EXPECT_EQ(a.people[k].created_at, b.people[k].created_at);
  }
  ASSERT_EQ(a.entries.size(), b.entries.size());
  for (size_t k = 0; k < a.entries.size(); ++k) ExpectEntriesEqual(a.entries[k], b.entries[k]);
  ASSERT_EQ(a.averages.size(), b.averages.size());
  for (size_t k = 0; k < a.averages.size(); ++k) ExpectAveragesEqual(a.averages[k], b.averages[k]);
}

}  // namespace expcap::library::testing
