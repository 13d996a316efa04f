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
#include <functional>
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
  // shape-predictor model file: its compiled form when the build made one for it (below), else
  // the file itself. Throws expcap::Error if it is missing or not such a model.
  static std::shared_ptr<const ShapeCascade> Load(const std::filesystem::path& path);
  // Parses the bytes of a model file (dlib's binary serialisation, version 1); `where` names the
  // source in errors. Throws expcap::Error for anything else.
  static ShapeCascade Parse(std::string_view bytes, const std::string& where);

  // The compiled form: the arrays Fit reads, as they are in memory (little-endian), with the
  // size and modification time of the dlib model it came from. The build writes it for the
  // default model (expcap_write_cascade, <stem>.cascade in the build's models folder or the
  // installed share/expcap); Load reads it instead of parsing dlib's file when that stamp
  // matches the model asked for: 66 MB read into place instead of 100 MB of dlib's
  // variable-length numbers (0.25 s CPU a run, the largest fixed cost of `expcap track`).
  struct SourceStamp {
    uint64_t size = 0;
    int64_t mtime_ns = 0;
  };
  static SourceStamp StampOf(const std::filesystem::path& model);
  std::string Compiled(const SourceStamp& stamp) const;
  // Reads a compiled cascade; `where` names it in errors; throws expcap::Error (one line) for
  // anything that is not one. `stamp` (optional) receives the source's stamp.
  static ShapeCascade ParseCompiled(std::string_view bytes, const std::string& where,
                                    SourceStamp* stamp = nullptr);
  // A smaller cascade of the first `levels` levels and `trees` trees of each (fuzz seeds).
  ShapeCascade Truncated(int levels, int trees) const;

  int num_parts() const { return num_parts_; }
  int num_levels() const { return static_cast<int>(levels_.size()); }
  // The starting shape of every fit: x0, y0, x1, ... in the unit square that dlib maps onto the
  // box's first and last pixels.
  const std::vector<float>& mean_shape() const { return mean_; }

  // The whole cascade from the model's mean shape in `box` (image pixels, dlib's detector
  // convention): dlib's shape_predictor(image, box) before its rounding to whole pixels.
  // `image`: 8-bit BGR (dlib's intensity (r + g + b) / 3) or gray. num_parts() points.
  std::vector<Eigen::Vector2d> Fit(const cv::Mat& image, const cv::Rect& box) const;

 private:
  class Reader;
  static ShapeCascade Read(Reader& in);
  // `data` holds the file's `size` bytes. The leaves (the last 65 MB) are used where they are
  // when `leaves_in_place` (Load: `data` is the file mapped in huge pages, which the caller then
  // makes the cascade's leaf_arena_), else copied into a huge-page block by
  // `read_leaves(destination, offset, bytes)` when given (from the file, so that the mapping's
  // leaf pages are never touched and counted twice), else from `data`.
  static ShapeCascade FromCompiled(
      const char* data, size_t size, const std::string& where, SourceStamp* stamp,
      const std::function<void(void*, size_t, size_t)>& read_leaves = {},
      bool leaves_in_place = false);
  static std::shared_ptr<const ShapeCascade> LoadCompiledFor(const std::filesystem::path& model);
  // A split node. The feature pixels are whole intensities (0-255, 0 outside the image), so
  // dlib's test `f[idx1] - f[idx2] > thresh` (float) is exactly `diff > floor(thresh)` on
  // integers, clamped to [-256, 255]; 8 bytes a node instead of 12: the splits a fit walks
  // (7500 trees) are, after the leaves, the most memory it reads. (Leaves quantised to 16 bits
  // made fits 30 % cheaper again, but a fit is chaotic in its inputs: lp_d14 frame 514 went
  // 12 % from dlib per frame, dlib's own floats 0.5 %: not kept.)
  struct Split {
    uint16_t idx1 = 0, idx2 = 0;  // feature pixels compared
    int16_t thresh = 0;
    int16_t unused = 0;
  };
  struct Level {
    // Feature pixels: anchor part and offset from it, in the mean shape's normalised frame.
    std::vector<uint32_t> anchor;
    std::vector<float> delta;  // x0, y0, x1, y1, ...
    int num_trees = 0, num_splits = 0, num_leaves = 0, depth = 0;  // per tree (complete trees)
    std::vector<Split> splits;       // num_trees * num_splits
    std::vector<float> leaves;  // as parsed; moved into leaf_arena_ (then empty)
    const float* leaf_data = nullptr;  // num_trees * num_leaves * 2 num_parts, contiguous
  };
  void RunLevels(const cv::Mat& image, const cv::Rect& box, std::vector<float>& shape) const;

  // All levels' leaves in one block of transparent huge pages (2 MB): a fit reads one leaf of
  // 544 B from each of its 7500 trees, scattered over 65 MB, and with 4 kB pages nearly every
  // read was a TLB miss on top of a cache miss (perf: 60 % of the cascade's samples on its
  // prefetches). One block, not one per level, so that at most one 2 MB page is part-used.
  // Either memory of the process's own (std::aligned_alloc, madvise(MADV_HUGEPAGE); `mapped` 0)
  // or the compiled file itself mapped read-only (`mapped` bytes, munmap): the page cache's own
  // 2 MB folios, which cost no copy and no zeroing of fresh huge pages (Load, LoadCompiledFor).
  struct LeafDeleter {
    size_t mapped;  // 0 (value-initialised by unique_ptr): aligned_alloc
    void operator()(void* p) const;
  };
  std::unique_ptr<void, LeafDeleter> leaf_arena_;
  int num_parts_ = 0;
  std::vector<float> mean_;  // x0, y0, ... normalised frame
  std::vector<Level> levels_;
};

}  // namespace expcap::tracking
