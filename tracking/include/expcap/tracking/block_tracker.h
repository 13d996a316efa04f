// The block-matching tracker of paper 6.1, steps 2 and 3, for one video, one frame at a time.
//
// Step 2 (stabilisation): the two inner eye corners (landmarks::kInnerEyeCornerLeft/Right) are
// matched first, in image pixels; the similarity (rotation, translation, optionally scale) that
// maps them back onto their first-frame positions is the frame's `stabilized_from_image`. The
// stabilised frame is therefore the first frame's pixel grid, in which only expression moves.
// Step 3 (block matching): every other point is matched in the stabilised frame. Nothing is
// warped but the compared pixels: each block and search window is sampled through
// image_from_stabilized (block_matcher.h).
//
// Template update (what keeps a track locked for minutes): each point keeps two templates, the
// first-frame block (never changes, no drift, but fails when the face looks different) and the
// previous-frame block (follows appearance change, but accumulates drift). A point is found with
// the previous-frame block over the full search range, then the first-frame block is searched
// close to that result and wins when it matches well: the track re-anchors to the first frame
// whenever the face returns to a look it had there. A per-part constraint pulls badly matched
// points along with their part (its well matched points' mean motion).
//
// Loss: when the matches become poor (mean NCC), the eye corners leave the image, or the
// stabilising scale jumps, the frame is marked lost (success = false) and the tracker waits for
// Reacquire() (the video driver re-detects the face).
#pragma once

#include <array>
#include <atomic>
#include <exception>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "expcap/landmarks/shape.h"
#include "expcap/landmarks/shape_model.h"
#include "expcap/tracking/block_matcher.h"

namespace expcap::tracking {

// Bias-corrected fits (see BlockTracker::FitTarget). The independent fit (dlib's shape
// predictor) has its own, face- and expression-dependent error (3-7 % IOD on generated faces, on
// the jaw contour above all) and its own convention for where a contour point lies; the given
// first-frame points (a user's annotation, paper 6.1) may follow another. Re-anchoring onto the
// raw fit imports both. Instead each point keeps an offset fit -> tracker, in the stabilised
// frame (first-frame pixels, so it turns and scales with the head), and the target of a refit
// is fit + offset: the fit then corrects the tracker's drift, not its convention.
struct RefitBiasOptions {
  // TrackVideo turns this off when the first points come from the detector (--init auto).
  bool enabled = true;
  // The offset is the mean disagreement over the first average_refits fits after Start() (a
  // few frames in, the tracker is still as good as its given points; one fit alone carries the
  // fit's frame-to-frame noise), then fixed, also through Reacquire(). Offsets shorter than dead_zone_iod (IOD
  // units) count as that noise and are shrunk by it. Measured: with detected first points
  // (--init auto) the offsets still reach 2-5 % (dlib's fit depends on its box: the detector's
  // vs DlibBoxFromShape), and keeping them raised the real-clip error vs dlib from 1.9 % to
  // 2.4-3.2 % mean; hence TrackVideo disables the correction there.
  int average_refits = 3;
  double dead_zone_iod = 0.01;
  // After that, the offset of a point keeps following the disagreement (running mean, weight
  // follow_rate per fit) on the frames where the point's first-frame template matches it with
  // NCC >= follow_min_ncc: the point then looks as it did when its position was given, so the
  // disagreement is mostly the fit's error, which changes with pose and expression (on the
  // generated clips dlib's brows move 5-10 % IOD against the truth with a surprise while the
  // well-anchored blocks stay within 0.5 %). Elsewhere the last offset is kept, so the fit still
  // corrects the drift of a point that no longer looks as it did. 0: fixed after average_refits.
  // Measured with given first points (session 6, tracking/README.md): six generated clips with
  // 20-degree turns, blinks and talking 3.55 % -> 2.58 % mean (with given_points_dead_zone_iod
  // 0.025 instead of 0.05); the annotated slice started from dlib's first-frame points 1.90 % ->
  // 1.64 % (2.31 % and 1.60 % with the offset also kept through Reacquire); in-memory
  // TrackSynthetic 0.553 -> 0.463 % mean, worst frame 3.94 -> 3.83 %. Rates
  // 0.1 / 0.3 and 0.85 / 0.95 NCC were each worse on one of the three; with --init auto (no
  // offset) the same rule put the slice at 1.24-1.73 % (real faces: dlib is the better
  // measurement even where the blocks match their first frame). Session 12: given points are
  // features by default (TrackVideoOptions::given_points), and TrackVideo sets this to 0 for
  // them; the rule serves given skin points (GivenPoints::kSkin, the generated clips' truth).
  double follow_rate = 0.2;
  double follow_min_ncc = 0.9;
};

struct BlockTrackerOptions {
  BlockMatchOptions match;      // blocks of all points, searched in the stabilised frame
  int reference_search = 16;    // search range (px) for the inner eye corners, in the image
  bool stabilize_scale = true;  // stabilisation includes scale (else rotation + translation)
  // Blocks on the face contour compare only pixels inside the first frame's face outline (jaw
  // closed over the forehead), so the background the head moves over does not drag them.
  bool mask_background = true;
  // First-frame template: searched within +-anchor_radius px of the previous-frame match; used
  // when its NCC is at least anchor_min_ncc.
  int anchor_radius = 1;
  double anchor_min_ncc = 0.75;
  // Part constraint: a point whose best NCC is below this moves with its part instead.
  double min_point_ncc = 0.4;
  // Plausibility (IOD units): a point's displacement from the first frame may differ from its
  // part's median displacement by at most part_tolerance (brows, eyes, nose) or
  // loose_part_tolerance (jaw and mouth, which open).
  double part_tolerance = 0.12;
  double loose_part_tolerance = 0.3;
  // Shape constraint (issue 7, "drift-free matching", as in constrained local models): the
  // matches are the local evidence, the 59-point shape model the global one. After the part
  // checks above, the model (TrackerShapeModel: Procrustes mean and PCA of 811 aligned LFPW
  // shapes, 98 % of the variance) is fitted to the points, each weighted by its NCC^2, and a
  // point farther than shape_tolerance_iod (IOD units) from the model's shape is pulled back onto
  // that distance. A bound, not a projection: the model cannot represent every face (the
  // generated clips' exact truth projected onto it is 1.3-1.6 % IOD off, mean), so a point keeps
  // its own evidence within the bound. Measured (tracking/README.md): six generated clips with
  // 20-degree turns, blinks, talking and blur, from their true first frame, mean 4.09 % without,
  // 3.30 / 3.31 / 3.55 / 3.45 % with 0.01 / 0.02 / 0.025 / 0.03 (blocks alone, --refit-every 0:
  // 5.69 % without, 3.09 % with 0.01, 3.75 % with 0.025); annotated slice 1.164 % without,
  // 1.142 / 1.157 / 1.163 / 1.163 %. But 0.01-0.02 put a generated wide-open surprise 5.7-8.7 %
  // off on one frame (chin and lower lip: LFPW has few such mouths; the in-memory TrackSynthetic
  // bound is 5 %), 0.025: worst frame 3.93 %, mean 0.555 % (0.566 % without). 0: off.
  double shape_tolerance_iod = 0.025;
  // Loss: mean point NCC below lost_mean_ncc, mean NCC of the first-frame templates (the face's
  // own appearance; the previous-frame ones would follow anything) below lost_first_ncc, both
  // eye-corner NCCs below lost_reference_ncc,
  // more than max_outside of an eye-corner window outside the image, or the stabilising scale
  // more than max_scale_change (ratio - 1) away from the first frame's (the stabilised frame
  // brings every image to the first frame's size, so the first-frame templates match a face half
  // or twice as large: generated faces swinging 0.54x-1.82x tracked on every frame, test
  // ShapeConstraint.FaceComingCloserAndGoingAwayStaysTracked; with 0.4 cap12_edit, whose face is
  // 0.7x its first size for most of the clip, was lost and re-detected 57 times, now 6, with the
  // same accuracy against dlib per frame)...
  double lost_mean_ncc = 0.3;
  double lost_first_ncc = 0.5;
  double lost_reference_ncc = 0.3;
  double max_outside = 0.4;
  double max_scale_change = 1.0;
  // ... or the eye corners' distance changed by more than this ratio - 1 since the previous frame:
  // a head does not come a quarter closer to the camera in one frame, a cut in an edited clip
  // does (lp_d14 frame 387 went 13.7 % from dlib per frame with the shape constraint when it
  // was not declared lost; the frame-to-frame change is 1-4 % median, 3-13 % p99 on the real
  // clips without cuts).
  double max_frame_scale_change = 0.25;
  // Largest change of the stabilising scale from one frame to the next (ratio - 1); the two
  // inner eye corners' distance says more (block_tracker.cc). 0: no bound.
  double max_frame_stab_scale_step = 0.03;
  RefitBiasOptions refit_bias;
  void Check() const;  // throws expcap::Error naming the bad field
};

struct TrackStep {
  bool success = false;
  landmarks::Shape shape_in_image;            // NaN when !success
  std::array<double, landmarks::kNumPoints> point_confidence{};  // 0..1 (NCC clipped at 0)
  double confidence = 0.0;                    // mean point confidence
  landmarks::Affine2d stabilized_from_image = landmarks::IdentityAffine();
  int evaluations = 0;                        // cost evaluations this frame (benchmarks)
};

class BlockTracker {
 public:
  explicit BlockTracker(const BlockTrackerOptions& options = {});

  // Starts on the first frame (8-bit BGR or gray) with its points in image pixels. Throws
  // expcap::Error if a point is not finite or outside the frame, or the eye corners coincide.
  void Start(const cv::Mat& frame, const landmarks::Shape& shape_in_image);
  // Tracks the next frame (same size as the first). Before Start() it is a programmer error.
  TrackStep Track(const cv::Mat& frame);
  // The same, calling `on_stabilised` as soon as the inner eye corners are matched (step 2, a
  // small part of the frame's cost) with the last shape carried along by the head's motion
  // since the last frame (previous points through the new stabilising similarity): a fit can
  // start from it while the other points are matched (track_video.h). Not called when Track
  // throws before.
  TrackStep Track(const cv::Mat& frame,
                  const std::function<void(const landmarks::Shape& predicted_in_image)>& on_stabilised);
  // From another thread while Track(frame, on_stabilised) runs (after on_stabilised was called,
  // e.g. on the second lane once the fit of the frame is done): matches some of the points Track
  // has not claimed yet (step 3) and returns when none is left; returns at once when Track is not
  // matching. Returns the number of points it matched. Each point is matched by the same code from the same inputs whichever thread takes
  // it, so the track is the same as without help (issue 7: the fit lane ~0.55 ms a frame, the
  // blocks' ~0.75 ms: the lane done first shares the rest).
  int HelpMatch();
  // After a loss: continues from points found by a detector in `frame`, keeping the first-frame
  // templates and stabilised frame. The frame's own result is returned (tracked from there).
  TrackStep Reacquire(const cv::Mat& frame, const landmarks::Shape& shape_in_image);

  // Correction by an independent fit of the same frame (dlib's shape predictor; paper 6.1 leaves
  // the first-frame points to the user, a detector is our user). FitTarget returns where the fit
  // says the points are in the tracker's own convention: with options().refit_bias enabled, the
  // fit plus each point's learned offset (RefitBiasOptions), else the fit itself. SetShape then
  // moves the points of the last tracked frame (e.g. to a fusion of track and fit, point_fusion.h)
  // and restarts the previous-frame template of each point that moved by at least min_move_px.
  // Both only after a successful Track() (no-ops when lost).
  landmarks::Shape FitTarget(const landmarks::Shape& fit_in_image);
  void SetShape(const cv::Mat& frame, const landmarks::Shape& shape_in_image,
                double min_move_px = 0.05);

  // Declares the face lost (e.g. colour segmentation found none): Track() must not be called
  // again before Reacquire().
  void MarkLost() { lost_ = true; }

  bool started() const { return started_; }
  bool lost() const { return lost_; }
  const landmarks::Shape& first_shape_in_image() const { return first_shape_; }
  // The last successful shape (image pixels); NaN before Start().
  const landmarks::Shape& last_shape_in_image() const { return last_shape_; }
  const BlockTrackerOptions& options() const { return options_; }
  // Per point, the NCC of its first-frame template near the last successful frame's match
  // (TrackVideoOptions::given_points_dead_zone_iod).
  const std::array<double, landmarks::kNumPoints>& last_first_ncc() const { return last_first_ncc_; }
  // Per point, the NCC of its first-frame template at `shape_in_image`'s point on `frame`, the
  // frame just tracked (sampled sub-pixel in its stabilised frame, as the matches are); NaN for
  // a point that is not finite, and all NaN when lost or not started.
  std::array<double, landmarks::kNumPoints> FirstTemplateNcc(const cv::Mat& frame,
                                                             const landmarks::Shape& shape_in_image);

 private:
  struct PointState {
    Patch first, first_half;  // first-frame template (and half resolution for kPyramid)
    RefineTerms first_terms;  // the first template's least-squares terms (computed once)
    Patch prev, prev_half;    // previous-frame template
    // prev (and prev_half) are still to be sampled from template_gray_ at prev_centre (stabilised
    // px) through template_map_ (DeferTemplates).
    bool prev_pending = false;
    Eigen::Vector2d prev_centre = Eigen::Vector2d::Zero();
    Eigen::Vector2d in_stab = Eigen::Vector2d::Zero();   // position, stabilised frame (px)
    Eigen::Vector2d velocity = Eigen::Vector2d::Zero();  // last motion in the frame it is matched in
  };
  struct PointMatch {
    Eigen::Vector2d position;  // in the frame the window was sampled in
    double ncc = 0.0;
    double outside = 0.0;
    double first_ncc = 0.0;  // NCC of the first-frame template near the match
    bool anchored = false;   // the first-frame template won
    int evaluations = 0;
  };

  PointMatch MatchPoint(const cv::Mat& gray, PointState& p, const landmarks::Affine2d& image_from_frame,
                        const Eigen::Vector2d& centre_in_frame, int search);
  // Step 3's points, claimed one at a time by Track and HelpMatch. Open from before
  // on_stabilised until every claimed point is done; the inputs live in Track's frame.
  struct SharedMatch {
    std::atomic<bool> open{false};
    std::atomic<int> next{0};  // next point index to claim
    std::atomic<int> done{0};  // points finished (or skipped: the eye corners)
    const cv::Mat* gray = nullptr;
    const landmarks::Affine2d* image_from_stab = nullptr;
    std::array<PointMatch, landmarks::kNumPoints> results;
    std::atomic<bool> failed{false};
    std::exception_ptr error;  // the first MatchPoint failure (set by the thread that failed first)
  };
  // Claims and matches one point of shared_; false when none is left.
  bool MatchNextPoint();
  void UpdateTemplates(const cv::Mat& gray, const landmarks::Affine2d& image_from_stab);
  // The previous-frame templates of the frame just tracked, sampled when they are first matched
  // (issue 7): SetShape moves most points after the fit, so sampling them at the end of Track was
  // mostly redone, and both ran on the blocks' lane alone; a template sampled while the next
  // frame's points are matched is shared by both lanes. The face region of `gray` is copied into
  // template_gray_ (the frame may be gone or its buffer reused by then) and each template is
  // sampled from the copy, through the same map: the same samples. A template whose samples
  // would leave the copied region is sampled at once.
  void DeferTemplates(const cv::Mat& gray);
  bool DeferTemplate(PointState& p);  // marks p's template pending if it can be; false: sample now
  void SamplePending(PointState& p);
  // Grey version of `frame` in gray_ (whole frame, or only the face region around the last shape).
  cv::Mat ToGray(const cv::Mat& frame, bool face_region_only);

  BlockTrackerOptions options_;
  bool started_ = false;
  bool lost_ = false;
  cv::Size size_;
  landmarks::Shape first_shape_;
  landmarks::Shape last_shape_;
  double first_reference_distance_ = 0.0;  // |p38 - p41| in the first frame, px
  landmarks::Affine2d image_from_stab_ = landmarks::IdentityAffine();
  std::array<Eigen::Vector2d, 2> reference_in_image_;  // eye corners, previous frame
  std::array<Eigen::Vector2d, 2> reference_velocity_;
  std::vector<PointState> points_;
  std::array<double, landmarks::kNumPoints> last_confidence_{};
  // Per point, the NCC of its first-frame template at the last match (RefitBiasOptions).
  std::array<double, landmarks::kNumPoints> last_first_ncc_{};
  // Refit offset per point (stabilised px): tracker minus fit, learned by FitTarget().
  std::array<Eigen::Vector2d, landmarks::kNumPoints> fit_bias_in_stab_{};
  int bias_samples_ = 0;  // fits averaged into fit_bias_in_stab_
  cv::Mat gray_;  // grey conversion buffer, frame size
  cv::Rect gray_valid_;  // the part of ToGray's last result that is this frame's
  cv::Mat template_gray_;  // frame size; template_roi_ holds the last tracked frame's pixels
  cv::Rect template_roi_;
  landmarks::Affine2d template_map_ = landmarks::IdentityAffine();  // its image_from_stab_
  bool templates_deferred_ = false;  // template_gray_ is the last Track's frame
  const uint8_t* tracked_frame_data_ = nullptr;  // that frame's pixels (SetShape's check)
  std::unique_ptr<SharedMatch> shared_ = std::make_unique<SharedMatch>();
};

// The shipped 59-point shape model (models/shape_model_59.json through FindDataFile), read
// once. Throws expcap::Error when the file is missing or damaged.
const landmarks::PointDistributionModel& TrackerShapeModel();

// The similarity mapping image points (a_now, b_now) onto (a_ref, b_ref) (stabilized_from_image
// for the eye corners, paper 6.1 step 2). Without scale, the map is a rotation about the
// midpoint plus the midpoint translation.
landmarks::Affine2d SimilarityFromTwoPoints(const Eigen::Vector2d& a_now, const Eigen::Vector2d& b_now,
                                            const Eigen::Vector2d& a_ref, const Eigen::Vector2d& b_ref,
                                            bool with_scale);

}  // namespace expcap::tracking
