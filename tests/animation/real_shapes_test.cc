// The four expressions on caricatures of the 811 annotated LFPW faces at intensities 1, 2 and 3
// (issue 9): how many frames break a caricature constraint before the adjustment, and that none
// does after it. Skips when shared/data is absent.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <vector>

#include <gtest/gtest.h>

#include "expcap/animation/animate.h"
#include "expcap/caricature/caricature.h"
#include "expcap/caricature/eigenspace.h"
#include "expcap/landmarks/formats.h"
#include "test_faces.h"
#include "test_support.h"

namespace expcap::animation {
namespace {

TEST(RealShapes, FourExpressionsOnCaricaturesAtOneToThreeTimesAreAdjustedToSoundFrames) {
  EXPCAP_REQUIRE_SHARED_DATA("shapes/lfpw_train_68pt");
  std::vector<std::filesystem::path> files;
  for (const auto& e :
       std::filesystem::directory_iterator(expcap::testing::SharedDataDir() / "shapes/lfpw_train_68pt")) {
    if (e.path().extension() == ".pts") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  ASSERT_EQ(files.size(), 811u);
  // EXPCAP_FULL=1: every face (2.5 min of CPU); by default every 9th (91 faces, about 17 s of
  // CPU since Adjust factors sparsely; every 27th took 3 min before).
  const size_t step = std::getenv("EXPCAP_FULL") != nullptr ? 1 : 9;
  std::vector<landmarks::Shape> faces;
  for (const auto& f : files) faces.push_back(landmarks::ReadPts(f));
  // The eigenspace of the same 811 faces (what the shipped model is built from).
  const caricature::Eigenspace space = caricature::BuildEigenspace(faces);
  const samples::Expression expressions[] = {samples::Expression::kHappiness,
                                             samples::Expression::kAnger, samples::Expression::kFear,
                                             samples::Expression::kSurprise};
  std::printf("intensity  expression  frames  violating before  after  backed off  max adjustment (IOD)\n");
  int64_t after_total = 0;
  for (double k : {1.0, 2.0, 3.0}) {
    caricature::CaricatureOptions co;
    co.shape = k;
    co.arrangement = k;
    std::vector<caricature::Caricature> cars(files.size());
    for (size_t i = 0; i < files.size(); i += step) cars[i] = caricature::MakeCaricature(faces[i], space, co);
    for (samples::Expression e : expressions) {
      int64_t frames = 0, before = 0, after = 0, backed_off = 0;
      double worst = 0;
      for (size_t i = 0; i < files.size(); i += step) {
        const landmarks::Shape& face = faces[i];
        const caricature::Caricature& car = cars[i];
        // The generator's population-mean expression (what the demo's library averages recover),
        // played with gain 1.5 and extrapolated by 0.5 past the apex: an extreme expression.
        const auto expression = testing::RampExpression(e, 21, 10, car.input_in_canonical);
        AnimateOptions o;
        o.scaling.gain = 1.5;
        o.extrapolation = 0.5;
        const Animation a = Animate(expression, face, car.in_image, o);
        frames += static_cast<int64_t>(a.frames.size());
        before += a.adjustments.frames_violating_before;
        after += a.adjustments.frames_violating_after;
        backed_off += a.adjustments.frames_backed_off;
        worst = std::max(worst, a.adjustments.max_displacement_iod);
      }
      std::printf("%9.0f  %-10s  %6lld  %16lld  %5lld  %10lld  %.3f\n", k,
                  std::string(samples::ExpressionName(e)).c_str(), static_cast<long long>(frames),
                  static_cast<long long>(before), static_cast<long long>(after),
                  static_cast<long long>(backed_off), worst);
      after_total += after;
    }
  }
  EXPECT_EQ(after_total, 0);
}

}  // namespace
}  // namespace expcap::animation
