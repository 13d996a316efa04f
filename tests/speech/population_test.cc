// The mouth population at a caricature's intensity (speech/population.h, paper 5.1 (1)): the
// interpolation, the file format, the builder, and the shipped table against a recomputation
// from the real shapes (when shared/data is present).
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <ostream>

#include <gtest/gtest.h>

#include "expcap/base/error.h"
#include "expcap/caricature/caricature.h"
#include "expcap/caricature/constraints.h"
#include "expcap/landmarks/formats.h"
#include "expcap/samples/synthetic.h"
#include "expcap/speech/population.h"
#include "test_support.h"

namespace expcap::speech {
namespace {

using landmarks::Shape;

// A table whose four statistics are known functions of the grid point: f(s, a) = c0 + c1 s +
// c2 a + c3 s a, which bilinear interpolation reproduces exactly between the grid points.
MouthPopulationTable BilinearTable() {
  MouthPopulationTable t;
  t.shape = {1, 1.5, 2, 3};
  t.arrangement = {1, 2, 3};
  t.training_size = 100;
  t.provenance = "made up";
  for (double s : t.shape) {
    for (double a : t.arrangement) {
      MouthPopulation p;
      p.width_mean = 0.6 + 0.02 * s + 0.01 * a + 0.003 * s * a;
      p.width_std = 0.08 + 0.05 * s - 0.01 * a + 0.002 * s * a;
      p.thickness_mean = 0.26 + 0.01 * s + 0.004 * a;
      p.thickness_std = 0.09 + 0.04 * s + 0.003 * s * a;
      p.count = 90 + static_cast<int>(s + a);
      t.entries.push_back(p);
    }
  }
  return t;
}

TEST(MouthPopulationTable, InterpolationIsExactOnTheGridAndBilinearBetween) {
  const MouthPopulationTable t = BilinearTable();
  t.Check("test");
  // On every grid point: the entry itself.
  for (size_t i = 0; i < t.shape.size(); ++i) {
    for (size_t j = 0; j < t.arrangement.size(); ++j) {
      const MouthPopulation p = PopulationAt(t, t.shape[i], t.arrangement[j]);
      EXPECT_DOUBLE_EQ(p.width_mean, t.At(i, j).width_mean);
      EXPECT_DOUBLE_EQ(p.width_std, t.At(i, j).width_std);
      EXPECT_DOUBLE_EQ(p.thickness_mean, t.At(i, j).thickness_mean);
      EXPECT_DOUBLE_EQ(p.thickness_std, t.At(i, j).thickness_std);
      // Its own count, also on the last grid values (the upper end of the last cell).
      EXPECT_EQ(p.count, t.At(i, j).count) << t.shape[i] << " " << t.arrangement[j];
    }
  }
  // Between them, unequal shape and arrangement intensities included: the bilinear function.
  for (double s : {1.2, 1.75, 2.5, 2.9}) {
    for (double a : {1.0, 1.3, 2.0, 2.7}) {
      const MouthPopulation p = PopulationAt(t, s, a);
      EXPECT_NEAR(p.width_mean, 0.6 + 0.02 * s + 0.01 * a + 0.003 * s * a, 1e-12) << s << " " << a;
      EXPECT_NEAR(p.width_std, 0.08 + 0.05 * s - 0.01 * a + 0.002 * s * a, 1e-12) << s << " " << a;
      EXPECT_NEAR(p.thickness_mean, 0.26 + 0.01 * s + 0.004 * a, 1e-12) << s << " " << a;
      EXPECT_NEAR(p.thickness_std, 0.09 + 0.04 * s + 0.003 * s * a, 1e-12) << s << " " << a;
    }
  }
}

TEST(MouthPopulationTable, OutsideTheGridTheNearestEdgeIsUsed) {
  const MouthPopulationTable t = BilinearTable();
  const MouthPopulation below = PopulationAt(t, 0.5, 0.0), corner = PopulationAt(t, 1, 1);
  EXPECT_DOUBLE_EQ(below.width_std, corner.width_std);
  EXPECT_DOUBLE_EQ(below.thickness_mean, corner.thickness_mean);
  const MouthPopulation beyond = PopulationAt(t, 5, 2.5), edge = PopulationAt(t, 3, 2.5);
  EXPECT_DOUBLE_EQ(beyond.width_mean, edge.width_mean);
  EXPECT_DOUBLE_EQ(beyond.thickness_std, edge.thickness_std);
  EXPECT_NE(beyond.provenance.find("nearest"), std::string::npos);
  EXPECT_EQ(PopulationAt(t, 1.5, 2).provenance, "made up, as caricatures at shape 1.5, arrangement 2");
  EXPECT_EQ(PopulationAt(t, 3, 3).provenance, "made up, as caricatures at shape 3, arrangement 3");
  EXPECT_EQ(PopulationAt(t, 1.7, 2).provenance, "made up, as caricatures at shape 1.7, arrangement 2 (interpolated)");
  EXPECT_THROW(PopulationAt(t, std::nan(""), 1), Error);
  // A grid of one intensity on an axis: constant along it.
  MouthPopulationTable line = t;
  line.arrangement = {2};
  line.entries.clear();
  for (size_t i = 0; i < t.shape.size(); ++i) line.entries.push_back(t.At(i, 1));
  EXPECT_DOUBLE_EQ(PopulationAt(line, 1.5, 1).width_mean, t.At(1, 1).width_mean);
  EXPECT_DOUBLE_EQ(PopulationAt(line, 1.5, 3).width_mean, t.At(1, 1).width_mean);
}

TEST(MouthPopulationTable, JsonRoundTripIsExactAndRoundingKeepsTheDigits) {
  const MouthPopulationTable t = BilinearTable();
  const MouthPopulationTable back = MouthPopulationTableFromJson(MouthPopulationTableToJson(t), "t");
  ASSERT_EQ(back.entries.size(), t.entries.size());
  EXPECT_EQ(back.shape, t.shape);
  EXPECT_EQ(back.arrangement, t.arrangement);
  EXPECT_EQ(back.training_size, t.training_size);
  EXPECT_EQ(back.provenance, t.provenance);
  for (size_t k = 0; k < t.entries.size(); ++k) {
    EXPECT_EQ(back.entries[k].width_mean, t.entries[k].width_mean);
    EXPECT_EQ(back.entries[k].thickness_std, t.entries[k].thickness_std);
    EXPECT_EQ(back.entries[k].count, t.entries[k].count);
  }
  const MouthPopulationTable rounded = MouthPopulationTableFromJson(MouthPopulationTableToJson(t, 6), "t");
  for (size_t k = 0; k < t.entries.size(); ++k) {
    EXPECT_NEAR(rounded.entries[k].width_std, t.entries[k].width_std, 5e-7 * t.entries[k].width_std);
  }
  testing::TempDir dir;
  SaveMouthPopulationTable(t, dir / "p.json", 0);
  EXPECT_EQ(LoadMouthPopulationTable(dir / "p.json").entries[5].width_mean, t.entries[5].width_mean);
}

TEST(MouthPopulationTable, MalformedFilesAreOneLineErrors) {
  const std::string good = MouthPopulationTableToJson(BilinearTable()).dump();
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    const size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return s.replace(at, from.size(), to);
  };
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"empty", ""},
      {"not JSON", "{\"format\": \n"},
      {"an array", "[1, 2]"},
      {"another format", replaced("expcap-mouth-population", "expcap-eigenspace")},
      {"a newer version", replaced("\"format_version\":1", "\"format_version\":7")},
      {"grid not ascending", replaced("\"shape\":[1.0,1.5,2.0,3.0]", "\"shape\":[1.0,2.0,1.5,3.0]")},
      {"grid too short for the entries", replaced("\"shape\":[1.0,1.5,2.0,3.0]", "\"shape\":[1.0,1.5,2.0]")},
      {"a negative std", replaced("\"width_std\":0.", "\"width_std\":-0.")},
      {"a std not a number", replaced("\"width_std\":0.", "\"width_std\":\"0.")},
      {"a huge number", replaced("\"width_mean\":0.", "\"width_mean\":1e999")},
      {"a count beyond the training size", replaced("\"count\":92", "\"count\":1000")},
      {"training size 1", replaced("\"training_size\":100", "\"training_size\":1")},
  };
  for (const auto& [what, text] : bad) {
    try {
      MouthPopulationTableFromText(text, "p.json");
      ADD_FAILURE() << what << ": accepted";
    } catch (const Error& e) {
      const std::string m = e.what();
      EXPECT_EQ(m.find('\n'), std::string::npos) << what << ": " << m;
      EXPECT_EQ(m.rfind("p.json", 0), 0u) << what << ": " << m;
    }
  }
}

// The builder on generated people: every entry is MouthPopulationOf the caricatures made directly
// at its grid point (the row-major order and the options are right).
TEST(MouthPopulationTable, BuilderMeasuresTheCaricaturesAtEachGridPoint) {
  std::vector<Shape> faces;
  for (int k = 0; k < 12; ++k) faces.push_back(samples::MakePerson(k, 11).neutral_in_face);
  const caricature::Eigenspace& space = caricature::DefaultEigenspace();
  const MouthPopulationTable t = BuildMouthPopulationTable(faces, space, {1, 2}, {1, 1.5, 2.5}, {}, "generated");
  ASSERT_EQ(t.entries.size(), 6u);
  EXPECT_EQ(t.space, space.provenance);
  for (size_t i = 0; i < 2; ++i) {
    for (size_t j = 0; j < 3; ++j) {
      caricature::CaricatureOptions co;
      co.shape = t.shape[i];
      co.arrangement = t.arrangement[j];
      const MouthPopulation p = MouthPopulationOf(PopulationCaricatures(faces, space, co), "direct");
      EXPECT_DOUBLE_EQ(t.At(i, j).width_mean, p.width_mean) << i << " " << j;
      EXPECT_DOUBLE_EQ(t.At(i, j).thickness_std, p.thickness_std) << i << " " << j;
      EXPECT_EQ(t.At(i, j).count, p.count);
    }
  }
  // At shape 1 and arrangement 1 the caricature is the face: the faces' own population.
  EXPECT_NEAR(t.At(0, 0).width_mean, MouthPopulationOf(faces, "faces").width_mean, 1e-9);
  // The shape intensity spreads the mouths (the caricature exaggerates their differences).
  EXPECT_GT(t.At(1, 0).width_std, t.At(0, 0).width_std);
}

TEST(MouthPopulationTable, TheShippedTableCoversOneToThreeTimes) {
  const MouthPopulationTable& t = DefaultMouthPopulationTable();
  EXPECT_EQ(t.shape.front(), 1.0);
  EXPECT_EQ(t.shape.back(), 3.0);
  EXPECT_EQ(t.arrangement.front(), 1.0);
  EXPECT_EQ(t.arrangement.back(), 3.0);
  EXPECT_EQ(t.training_size, 811);
  EXPECT_EQ(t.space, caricature::DefaultEigenspace().provenance);
  // Intensity 1 is the faces themselves (a few adjusted): the shipped intensity-1 statistics.
  const MouthPopulation one = PopulationAt(t, 1, 1);
  EXPECT_NEAR(one.width_mean, DefaultMouthPopulation().width_mean, 0.005);
  EXPECT_NEAR(one.width_std, DefaultMouthPopulation().width_std, 0.005);
  std::printf("shipped mouth population (width/IOD mean, std; thickness/IOD mean, std):\n");
  for (size_t i = 0; i < t.shape.size(); ++i) {
    for (size_t j = 0; j < t.arrangement.size(); ++j) {
      const MouthPopulation& p = t.At(i, j);
      std::printf("  shape %.1f arrangement %.1f: %d, %.4f %.4f, %.4f %.4f\n", t.shape[i], t.arrangement[j],
                  p.count, p.width_mean, p.width_std, p.thickness_mean, p.thickness_std);
    }
  }
}

std::vector<Shape> LfpwShapes() {
  std::vector<Shape> faces;
  const auto dir = testing::SharedDataDir() / "shapes/lfpw_train_68pt";
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() == ".pts") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  for (const auto& f : files) faces.push_back(landmarks::ReadPts(f));
  return faces;
}

// Every entry of the shipped table is what scripts/build-models.sh's command computes now from the
// 811 faces and the shipped eigenspace (25 x 811 caricatures, about a CPU minute): to the file's
// 6 significant digits (1e-5 relative). A change to the caricature (e.g. the adjustment's solver)
// that moves a statistic beyond that makes the table stale: rebuild it.
TEST(RealShapes, EveryShippedMouthPopulationEntryMatchesARecomputation) {
  EXPCAP_REQUIRE_SHARED_DATA("shapes/lfpw_train_68pt");
  const MouthPopulationTable& shipped = DefaultMouthPopulationTable();
  const auto t0 = std::chrono::steady_clock::now();
  const MouthPopulationTable again = BuildMouthPopulationTable(
      LfpwShapes(), caricature::DefaultEigenspace(), shipped.shape, shipped.arrangement, {}, "recomputed");
  ASSERT_EQ(again.entries.size(), shipped.entries.size());
  EXPECT_EQ(again.training_size, shipped.training_size);
  for (size_t k = 0; k < shipped.entries.size(); ++k) {
    const MouthPopulation &a = again.entries[k], &b = shipped.entries[k];
    const std::string at = "shape " + std::to_string(shipped.shape[k / shipped.arrangement.size()]) + " arrangement " +
                           std::to_string(shipped.arrangement[k % shipped.arrangement.size()]);
    EXPECT_EQ(a.count, b.count) << at;
    EXPECT_NEAR(a.width_mean, b.width_mean, 1e-5 * a.width_mean) << at;
    EXPECT_NEAR(a.width_std, b.width_std, 1e-5 * a.width_std) << at;
    EXPECT_NEAR(a.thickness_mean, b.thickness_mean, 1e-5 * a.thickness_mean) << at;
    EXPECT_NEAR(a.thickness_std, b.thickness_std, 1e-5 * a.thickness_std) << at;
  }
  std::printf("25 x 811 caricatures recomputed in %.1f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
}

// Over all 811 LFPW training faces as caricatures (shipped eigenspace) at one intensity: the
// shipped table's entry there is what a recomputation gives (to its 6 digits: 1e-5 relative), and spoken with the
// population `expcap speak` uses (the shipped table at that intensity), no basic shape of any
// caricature breaks a drawing constraint (caricature::CheckConstraints) nor speech's own layout
// where the caricature keeps it (5.1 (a), (b)).
struct Intensity {
  double shape, arrangement;
};
void PrintTo(const Intensity& k, std::ostream* os) { *os << "shape " << k.shape << ", arrangement " << k.arrangement; }
class RealCaricatures : public ::testing::TestWithParam<Intensity> {};

TEST_P(RealCaricatures, ShippedPopulationMatchesAndNoSpeechShapeBreaksAConstraint) {
  EXPCAP_REQUIRE_SHARED_DATA("shapes/lfpw_train_68pt");
  const Intensity k = GetParam();
  const std::vector<Shape> faces = LfpwShapes();
  ASSERT_EQ(faces.size(), 811u);
  caricature::CaricatureOptions co;
  co.shape = k.shape;
  co.arrangement = k.arrangement;
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<Shape> caricatures = PopulationCaricatures(faces, caricature::DefaultEigenspace(), co);
  const auto t1 = std::chrono::steady_clock::now();
  const MouthPopulation recomputed = MouthPopulationOf(caricatures, "recomputed");
  const MouthPopulationTable& table = DefaultMouthPopulationTable();
  const MouthPopulation shipped = PopulationAt(table, k.shape, k.arrangement);
  EXPECT_EQ(recomputed.count, shipped.count);
  EXPECT_NEAR(recomputed.width_mean, shipped.width_mean, 1e-5 * recomputed.width_mean);
  EXPECT_NEAR(recomputed.width_std, shipped.width_std, 1e-5 * recomputed.width_std);
  EXPECT_NEAR(recomputed.thickness_mean, shipped.thickness_mean, 1e-5 * recomputed.thickness_mean);
  EXPECT_NEAR(recomputed.thickness_std, shipped.thickness_std, 1e-5 * recomputed.thickness_std);
  int spoken = 0, degenerate = 0, scaled = 0, adjusted = 0;
  for (const Shape& face : caricatures) {
    std::optional<MouthModel> built;
    try {
      built.emplace(face, shipped);
    } catch (const Error&) {
      ++degenerate;  // no closed mouth to fit (a lip point far beyond its corners)
      continue;
    }
    ++spoken;
    ASSERT_TRUE(built->constraints_held());
    if (built->face_adjusted()) ++adjusted;
    const bool layout = MouthLayoutProblem(face).empty();
    for (Viseme v : kAllVisemes) {
      const auto violations = caricature::CheckConstraints(built->Shape(v));
      ASSERT_TRUE(violations.empty()) << VisemeName(v) << ": " << caricature::Describe(violations.front());
      if (layout) {
        ASSERT_EQ(MouthLayoutProblem(built->Shape(v)), "") << VisemeName(v);
      }
    }
    scaled += built->shapes_scaled();
  }
  const auto t2 = std::chrono::steady_clock::now();
  std::printf("shape %.1f arrangement %.1f: %zu of %zu caricatures sound, %d spoken (%d degenerate mouths), %d "
              "faces adjusted by the mouth model, %d of %d shapes scaled back, none breaks a constraint; "
              "population width/IOD %.4f +- %.4f, thickness/IOD %.4f +- %.4f; %.1f s caricatures, %.1f s mouths\n",
              k.shape, k.arrangement, caricatures.size(), faces.size(), spoken, degenerate, adjusted, scaled,
              7 * spoken, recomputed.width_mean, recomputed.width_std, recomputed.thickness_mean,
              recomputed.thickness_std, std::chrono::duration<double>(t1 - t0).count(),
              std::chrono::duration<double>(t2 - t1).count());
  EXPECT_GT(spoken, 800);
}

INSTANTIATE_TEST_SUITE_P(OneToThreeTimes, RealCaricatures,
                         ::testing::Values(Intensity{1, 1}, Intensity{1.5, 1.5}, Intensity{2, 2},
                                           Intensity{2.5, 2}, Intensity{3, 3}),
                         [](const ::testing::TestParamInfo<Intensity>& info) {
                           auto name = [](double x) {
                             std::string s = std::to_string(static_cast<int>(std::lround(10 * x)));
                             return s;
                           };
                           return "shape" + name(info.param.shape) + "_arrangement" + name(info.param.arrangement);
                         });

}  // namespace
}  // namespace expcap::speech
