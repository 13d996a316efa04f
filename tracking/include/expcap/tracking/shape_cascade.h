// Kazemi & Sullivan's cascade of regression trees ("One millisecond face alignment with an
// ensemble of regression trees", CVPR 2014), evaluated by expcap on dlib's model file
// (shape_predictor_68_face_landmarks.dat, Debian libdlib-data). dlib's own shape_predictor gives
// the same points, but:
//  - it rounds them to whole pixels (dlib::point): at the 60-100 px inter-ocular distances of
//    the real clips that is 0.3-0.5 % IOD of quantisation noise per point; Fit() keeps the
//    cascade's sub-pixel result;
//  - its loader reads the 100 MB file one float at a time through an istream (0.4-0.5 s CPU,
//    the largest fixed cost of a short `expcap track` run); Load() parses dlib's serialisation
//    format through a plain buffer (about 2x faster) into contiguous arrays.
// Coordinates: image pixels (x right, y down); the cascade itself works in the box-normalised
// frame (box top-left = (0, 0), bottom-right = (1, 1)), as dlib does.
#pragma once

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace expcap::tracking {


class ShapeCascade {
 public:
  // Loads (or reuses: cached per canonical path, immutable, shared by all users) a dlib
  // shape-predictor model file. Throws expcap::Error if it is missing or not such a model.
  static std::shared_ptr<const ShapeCascade> Load(const std::filesystem::path& path);
  // Parses the bytes of a model file (dlib's binary serialisation, version 1); `where` names the
  // source in errors. Throws expcap::Error for anything else.
  static ShapeCascade Parse(std::string_view bytes, const std::string& where);

  int num_parts() const { return num_parts_; }
  int num_levels() const { return static_cast<int>(levels_.size()); }

  // The whole cascade from the model's mean shape in `box` (image pixels, dlib's detector
  // convention): dlib's shape_predictor(image, box) before its rounding to whole pixels.
  // `image`: 8-bit BGR (dlib's intensity (r + g + b) / 3) or gray. num_parts() points.
  std::vector<Eigen::Vector2d> Fit(const cv::Mat& image, const cv::Rect& box) const;

 private:
  class Reader;
  static ShapeCascade Read(Reader& in);
  struct Split {
    uint32_t idx1 = 0, idx2 = 0;  // feature pixels compared
    float thresh = 0.f;
  };
  struct Level {
    // Feature pixels: anchor part and offset from it, in the mean shape's normalised frame.
    std::vector<uint32_t> anchor;
    std::vector<float> delta;  // x0, y0, x1, y1, ...
    int num_trees = 0, num_splits = 0, num_leaves = 0;  // per tree (complete binary trees)
    std::vector<Split> splits;                          // num_trees * num_splits
    std::vector<float> leaves;  // as parsed; moved into leaf_arena_ (then empty)
    const float* leaf_data = nullptr;  // num_trees * num_leaves * 2 num_parts, contiguous
  };
  std::vector<Eigen::Vector2d> Run(const cv::Mat& image, const cv::Rect& box,
                                   std::vector<float> shape) const;

  // All levels' leaves in one block of transparent huge pages (2 MB, madvise): a fit reads one
  // leaf of 544 B from each of its 7500 trees, scattered over 65 MB, and with 4 kB pages nearly
  // every read was a TLB miss on top of a cache miss (perf: 60 % of the cascade's samples on its
  // prefetches). One block, not one per level, so that at most one 2 MB page is part-used.
  struct FreeDeleter {
    void operator()(float* p) const { std::free(p); }
  };
  std::unique_ptr<float, FreeDeleter> leaf_arena_;
  int num_parts_ = 0;
  std::vector<float> mean_;  // x0, y0, ... normalised frame
  std::vector<Level> levels_;
};

}  // namespace expcap::tracking
