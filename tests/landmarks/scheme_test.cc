// The 59-point scheme against shared/docs/point-scheme.md.
#include "expcap/landmarks/scheme.h"

#include <set>

#include <gtest/gtest.h>

namespace expcap::landmarks {
namespace {

TEST(Scheme, PointsAreInIndexOrderWithUniqueNames) {
  ASSERT_EQ(Points().size(), static_cast<size_t>(kNumPoints));
  std::set<std::string_view> names;
  for (int i = 0; i < kNumPoints; ++i) {
    EXPECT_EQ(Points()[static_cast<size_t>(i)].index, i);
    EXPECT_EQ(Point(i).index, i);
    EXPECT_TRUE(names.insert(Point(i).name).second) << "duplicate name " << Point(i).name;
  }
}

TEST(Scheme, Ibug68MappingFollowsTheDocumentedRule) {
  // expcap = iBUG for 0..27, iBUG - 1 for 29..59; 28 and 60..67 are not tracked.
  for (int ibug = 0; ibug < kNumIbugPoints; ++ibug) {
    const auto e = FromIbug68(ibug);
    if (ibug == 28 || ibug >= 60) {
      EXPECT_FALSE(e.has_value()) << ibug;
    } else {
      ASSERT_TRUE(e.has_value()) << ibug;
      EXPECT_EQ(*e, ibug < 28 ? ibug : ibug - 1);
      EXPECT_EQ(ToIbug68(*e), ibug);
    }
  }
  for (int i = 0; i < kNumPoints; ++i) EXPECT_EQ(FromIbug68(ToIbug68(i)), i);
  EXPECT_FALSE(FromIbug68(-1).has_value());
  EXPECT_FALSE(FromIbug68(68).has_value());
}

TEST(Scheme, PartsCoverEveryPointExactlyOnceAndMatchPointInfo) {
  std::vector<int> count(kNumPoints, 0);
  for (Part p : kAllParts) {
    for (int i : PartPoints(p)) {
      ASSERT_GE(i, 0);
      ASSERT_LT(i, kNumPoints);
      ++count[static_cast<size_t>(i)];
      EXPECT_EQ(Point(i).part, p) << "point " << i;
    }
  }
  for (int i = 0; i < kNumPoints; ++i) EXPECT_EQ(count[static_cast<size_t>(i)], 1) << i;
}

TEST(Scheme, PartSizesAndClosedContoursMatchTheDocument) {
  EXPECT_EQ(PartPoints(Part::kJaw).size(), 17u);
  EXPECT_EQ(PartPoints(Part::kBrowLeft).size(), 5u);
  EXPECT_EQ(PartPoints(Part::kBrowRight).size(), 5u);
  EXPECT_EQ(PartPoints(Part::kNose).size(), 8u);
  EXPECT_EQ(PartPoints(Part::kEyeLeft).size(), 6u);
  EXPECT_EQ(PartPoints(Part::kEyeRight).size(), 6u);
  EXPECT_EQ(PartPoints(Part::kMouth).size(), 12u);
  EXPECT_TRUE(PartIsClosed(Part::kEyeLeft));
  EXPECT_TRUE(PartIsClosed(Part::kEyeRight));
  EXPECT_TRUE(PartIsClosed(Part::kMouth));
  EXPECT_FALSE(PartIsClosed(Part::kJaw));
  EXPECT_FALSE(PartIsClosed(Part::kBrowLeft));
  EXPECT_FALSE(PartIsClosed(Part::kNose));
}

TEST(Scheme, PartNamesRoundTrip) {
  for (Part p : kAllParts) {
    const auto back = PartFromName(PartName(p));
    ASSERT_TRUE(back.has_value()) << PartName(p);
    EXPECT_EQ(*back, p);
  }
  EXPECT_FALSE(PartFromName("ear").has_value());
  EXPECT_EQ(PartName(Part::kEyeLeft), "eye_left");
}

TEST(Scheme, RolePointsAreTheDocumentedOnes) {
  EXPECT_EQ(Point(kInnerEyeCornerLeft).name, "eye_left_inner_corner");
  EXPECT_EQ(Point(kInnerEyeCornerRight).name, "eye_right_inner_corner");
  EXPECT_EQ(Point(kOuterEyeCornerLeft).name, "eye_left_outer_corner");
  EXPECT_EQ(Point(kOuterEyeCornerRight).name, "eye_right_outer_corner");
  EXPECT_EQ(ToIbug68(kNoseBottom), 33);  // iBUG 33 = bottom centre of the nose
  EXPECT_EQ(ToIbug68(kInterOcularA), 36);
  EXPECT_EQ(ToIbug68(kInterOcularB), 45);
  EXPECT_EQ(ToIbug68(kUpperLipTop), 51);
  EXPECT_EQ(ToIbug68(kLowerLipBottom), 57);
  EXPECT_EQ(ToIbug68(kMouthCornerLeft), 48);
  EXPECT_EQ(ToIbug68(kMouthCornerRight), 54);
}

TEST(Scheme, ArrangementGroupsAreThePaperSection32Groups) {
  auto same = [](std::span<const int> a, std::span<const int> b) {
    return std::equal(a.begin(), a.end(), b.begin(), b.end());
  };
  EXPECT_TRUE(same(ArrangementGroup(ArrangementPoint::kBrowLeft), PartPoints(Part::kBrowLeft)));
  EXPECT_TRUE(same(ArrangementGroup(ArrangementPoint::kBrowRight), PartPoints(Part::kBrowRight)));
  EXPECT_TRUE(same(ArrangementGroup(ArrangementPoint::kEyeLeft), PartPoints(Part::kEyeLeft)));
  EXPECT_TRUE(same(ArrangementGroup(ArrangementPoint::kEyeRight), PartPoints(Part::kEyeRight)));
  EXPECT_TRUE(same(ArrangementGroup(ArrangementPoint::kMouth), PartPoints(Part::kMouth)));
  const auto nose = ArrangementGroup(ArrangementPoint::kNoseBottom);
  ASSERT_EQ(nose.size(), 1u);
  EXPECT_EQ(nose[0], kNoseBottom);
  EXPECT_EQ(ArrangementName(ArrangementPoint::kMouth), "mouth");
}

}  // namespace
}  // namespace expcap::landmarks
