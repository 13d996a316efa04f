// Eigenspaces of the part shapes and of the part arrangement (paper 3.1 step 1, 3.2): a training
// population of faces is put into the normalisation canonical frame (normalize/canonical.h,
// TriangleCanonicalFromImage: outer eye corners and nose bottom, paper 6.2 step 1), and a PCA
// (landmarks::Pca) is taken of every part's shape (its points relative to its own centre, size
// kept; face_model.h says why) and of the six arrangement points. Up to m = 15 eigenvectors per
// space (the paper's m), bounded by the dimension of the space.
//
// File (JSON, one object):
//   {"format": "expcap-eigenspace", "version": 1, "scheme": "expcap59",
//    "frame": "canonical-triangle", "canonical_triangle_area": 0.3,
//    "part_shape": "relative to the part centre, size not normalised",
//    "training_size": N, "provenance": "...", "mean_face": [[x, y] * 59],
//    "parts": {"jaw": {"points": [0, ..., 16], "pca": PCA}, "brow_left": {...}, ... all 7},
//    "arrangement": {"points": ["brow_left", "brow_right", "eye_left", "eye_right",
//                               "nose_bottom", "mouth"], "pca": PCA}}
// where PCA is landmarks::Pca::ToJson ("format": "expcap-pca"; a part's vector is its points
// x0, y0, x1, y1, ... in scheme order, canonical units). Readers refuse other formats, newer
// versions, another scheme or frame, missing parts, point lists that differ from the scheme and
// PCA dimensions that do not match the points, with a one-line error naming the file and field.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "expcap/base/progress.h"
#include "expcap/landmarks/scheme.h"
#include "expcap/landmarks/shape.h"
#include "expcap/landmarks/shape_model.h"

namespace expcap::caricature {

inline constexpr int kEigenspaceFormatVersion = 1;
// The shipped default, found through FindDataFile (base/data_path.h).
inline constexpr const char* kDefaultEigenspaceFile = "caricature_eigenspace.json";

struct EigenspaceOptions {
  // The paper's m = 15; each space is also bounded by its dimension (2 x points - 2 for a part,
  // whose centre is removed) and by the training size - 1.
  int max_components = 15;
  // Stop adding components once they explain this much of a space's variance. 1 keeps all up to
  // max_components, so the shape is split into the m components and a residual only by m.
  double max_explained_fraction = 1.0;
  void Check() const;
};

struct Eigenspace {
  std::map<landmarks::Part, landmarks::Pca> parts;  // all seven parts
  landmarks::Pca arrangement;                        // 12 dims: the 6 points, x and y
  // The mean of the training faces in the canonical frame (all 59 points): the average face of
  // Fig. 2 c, and the reference of the uniform-exaggeration baseline.
  landmarks::Shape mean_face;
  int training_size = 0;
  std::string provenance;
  int format_version = kEigenspaceFormatVersion;

  const landmarks::Pca& part(landmarks::Part p) const;
};

// Builds from faces in image pixels (each face normalised by its own triangle). Throws
// expcap::Error for fewer than 3 faces, a face with non-finite points or a degenerate triangle
// (naming its index), or bad options. Progress: faces normalised.
Eigenspace BuildEigenspace(const std::vector<landmarks::Shape>& faces_in_image,
                           const EigenspaceOptions& options = {}, std::string provenance = {},
                           const ProgressFn& progress = {});

// significant_digits as landmarks::Pca::ToJson (0 = exact, round trip bit-exact).
nlohmann::json EigenspaceToJson(const Eigenspace& space, int significant_digits = 0);
Eigenspace EigenspaceFromJson(const nlohmann::json& j, const std::string& where);
void SaveEigenspace(const Eigenspace& space, const std::filesystem::path& path,
                    int significant_digits = 0);  // atomic
Eigenspace LoadEigenspace(const std::filesystem::path& path);

// The shipped eigenspace (models/caricature_eigenspace.json, 811 LFPW faces), loaded once.
// Throws expcap::Error when it cannot be found or read.
const Eigenspace& DefaultEigenspace();

// Coefficients of a face in each space (eq. 1), in canonical units: the face's deviation from
// the mean projected on the eigenvectors. Used by `eigenspace show` and by the exaggeration.
struct FaceCoefficients {
  std::map<landmarks::Part, Eigen::VectorXd> parts;
  Eigen::VectorXd arrangement;
};
// face_in_canonical: a face already in the canonical frame.
FaceCoefficients ProjectFace(const Eigenspace& space, const landmarks::Shape& face_in_canonical);

}  // namespace expcap::caricature
