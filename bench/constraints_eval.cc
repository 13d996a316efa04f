// Robustness of the merge constraints (issue 8): over a folder of annotated faces, the classic
// uniform exaggeration away from the (similarity-aligned) mean face at several factors, the count
// of faces violating the constraints before and after Adjust, per kind, displacement and time.
//   constraints_eval FOLDER_OF_PTS [OUT_DIR_FOR_PICTURES]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <Eigen/LU>
#include <opencv2/imgcodecs.hpp>

#include "expcap/caricature/constraints.h"
#include "expcap/landmarks/formats.h"
#include "expcap/viz/draw_shape.h"

using namespace expcap;
using landmarks::Shape;

namespace {

Eigen::Matrix2Xd M(const Shape& s) { return s.AsMatrix(); }

// Least-squares similarity from -> to (closed form in 2-D), as a 3x3 homogeneous matrix.
Eigen::Matrix3d FitSim(const Eigen::Matrix2Xd& from, const Eigen::Matrix2Xd& to) {
  const Eigen::Vector2d cf = from.rowwise().mean(), ct = to.rowwise().mean();
  double a = 0, b = 0, n = 0;
  for (Eigen::Index i = 0; i < from.cols(); ++i) {
    const Eigen::Vector2d f = from.col(i) - cf, t = to.col(i) - ct;
    a += f.dot(t);
    b += f.x() * t.y() - f.y() * t.x();
    n += f.squaredNorm();
  }
  a /= n, b /= n;
  Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
  m(0, 0) = a, m(0, 1) = -b, m(1, 0) = b, m(1, 1) = a;
  m.topRightCorner<2, 1>() = ct - m.topLeftCorner<2, 2>() * cf;
  return m;
}

// Mean face by iterated similarity alignment (Eigen::umeyama), in the first face's frame.
Eigen::Matrix2Xd MeanFace(const std::vector<Shape>& faces) {
  Eigen::Matrix2Xd mean = M(faces[0]);
  for (int it = 0; it < 10; ++it) {
    Eigen::Matrix2Xd sum = Eigen::Matrix2Xd::Zero(2, landmarks::kNumPoints);
    for (const Shape& f : faces) {
      const Eigen::Matrix3d t = FitSim(M(f), mean);
      sum += (t.topLeftCorner<2, 2>() * M(f)).colwise() + t.topRightCorner<2, 1>();
    }
    mean = sum / static_cast<double>(faces.size());
  }
  return mean;
}

// Classic exaggeration: x' = mean + k (x - mean) in the mean's frame, mapped back.
Shape Classic(const Shape& f, const Eigen::Matrix2Xd& mean, double k) {
  const Eigen::Matrix3d t = FitSim(M(f), mean);
  const Eigen::Matrix2Xd a = (t.topLeftCorner<2, 2>() * M(f)).colwise() + t.topRightCorner<2, 1>();
  const Eigen::Matrix2Xd e = mean + k * (a - mean);
  const Eigen::Matrix3d inv = t.inverse();
  const Eigen::Matrix2Xd back = (inv.topLeftCorner<2, 2>() * e).colwise() + inv.topRightCorner<2, 1>();
  return Shape::FromMatrix(back);
}

void Picture(const Shape& before, const Shape& after, const std::string& path) {
  // Both in a 400x400 picture around the face.
  Eigen::Vector2d lo = before[0], hi = before[0];
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    lo = lo.cwiseMin(before[i]).cwiseMin(after[i]);
    hi = hi.cwiseMax(before[i]).cwiseMax(after[i]);
  }
  const double scale = 360.0 / (hi - lo).maxCoeff();
  auto map = [&](const Shape& s) {
    Shape o;
    for (int i = 0; i < landmarks::kNumPoints; ++i) o[i] = (s[i] - lo) * scale + Eigen::Vector2d(20, 20);
    return o;
  };
  cv::Mat img(400, 800, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::Mat left = img(cv::Rect(0, 0, 400, 400)), right = img(cv::Rect(400, 0, 400, 400));
  viz::DrawShapeOptions o;
  o.point_radius = 2;
  o.labels = true;
  viz::DrawShape(left, map(before), o);
  viz::DrawShapeWithReference(right, map(after), map(before), o, cv::Scalar(200, 200, 200));
  cv::imwrite(path, img);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: constraints_eval FOLDER [OUT_DIR]\n");
    return 2;
  }
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(argv[1])) {
    if (e.path().extension() == ".pts") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  std::vector<Shape> faces;
  for (const auto& f : files) faces.push_back(landmarks::ReadPts(f));
  const Eigen::Matrix2Xd mean = MeanFace(faces);
  const std::string out = argc > 2 ? argv[2] : "";
  {
    // Distribution of the smallest gap per kind over the faces as annotated (for the margins).
    std::vector<std::vector<double>> g(caricature::kNumConstraintKinds);
    for (const Shape& f : faces) {
      const auto gaps = caricature::SmallestGaps(f);
      for (int k = 0; k < caricature::kNumConstraintKinds; ++k) g[static_cast<size_t>(k)].push_back(gaps[static_cast<size_t>(k)]);
    }
    std::printf("smallest gap per kind over the annotated faces (IOD): min / 1%% / 5%% / median\n");
    for (int k = 0; k < caricature::kNumConstraintKinds; ++k) {
      auto& v = g[static_cast<size_t>(k)];
      std::sort(v.begin(), v.end());
      const size_t n = v.size();
      std::printf("  %-16s %8.3f %8.3f %8.3f %8.3f\n",
                  std::string(caricature::ConstraintName(static_cast<caricature::ConstraintKind>(k))).c_str(),
                  v[0], v[n / 100], v[n / 20], v[n / 2]);
    }
  }
  const int limit = argc > 4 ? std::atoi(argv[4]) : static_cast<int>(faces.size());
  faces.resize(std::min(faces.size(), static_cast<size_t>(limit)));
  for (double k : {1.0, 2.0, 3.0}) {
    int broken_before = 0, broken_after = 0;
    std::map<std::string, int> kinds;
    std::vector<double> disp;
    double t_check = 0, t_adjust = 0;
    double worst = -1, slowest = 0;
    size_t worst_i = 0;
    for (size_t i = 0; i < faces.size(); ++i) {
      const Shape s = Classic(faces[i], mean, k);
      auto t0 = std::chrono::steady_clock::now();
      const auto v = caricature::CheckConstraints(s);
      auto t1 = std::chrono::steady_clock::now();
      const auto r = caricature::Adjust(s);
      auto t2 = std::chrono::steady_clock::now();
      t_check += std::chrono::duration<double>(t1 - t0).count();
      t_adjust += std::chrono::duration<double>(t2 - t1).count();
      slowest = std::max(slowest, std::chrono::duration<double>(t2 - t1).count());
      if (!v.empty()) {
        ++broken_before;
        for (const auto& x : v) kinds[std::string(caricature::ConstraintName(x.kind))]++;
        disp.push_back(r.max_displacement_iod);
        if (r.max_displacement_iod > worst) worst = r.max_displacement_iod, worst_i = i;
        if (k == 1.0 && argc > 3) {
          std::printf("%s:", files[i].filename().c_str());
          for (const auto& x : v) std::printf(" [%s]", caricature::Describe(x).c_str());
          std::printf("\n");
        }
      }
      if (!r.ok()) {
        ++broken_after;
        std::printf("  k=%g %s still:", k, files[i].filename().c_str());
        for (const auto& x : r.after) std::printf(" [%s]", caricature::Describe(x).c_str());
        std::printf("\n");
      }
    }
    std::sort(disp.begin(), disp.end());
    std::printf("k=%g: broken before %d / %zu, after %d; kinds:", k, broken_before, faces.size(),
                broken_after);
    for (const auto& [name, n] : kinds) std::printf(" %s=%d", name.c_str(), n);
    std::printf("\n  max displacement IOD: median %.4f, max %.4f; check %.1f us, adjust %.3f ms "
                "(mean over all faces), slowest adjust %.1f ms\n",
                disp.empty() ? 0 : disp[disp.size() / 2], disp.empty() ? 0 : disp.back(),
                1e6 * t_check / faces.size(), 1e3 * t_adjust / faces.size(), 1e3 * slowest);
    if (!out.empty() && worst >= 0) {
      const Shape s = Classic(faces[worst_i], mean, k);
      Picture(s, caricature::Adjust(s).shape,
              out + "/worst_k" + std::to_string(static_cast<int>(k)) + "_" +
                  files[worst_i].stem().string() + ".png");
    }
  }
  return 0;
}
