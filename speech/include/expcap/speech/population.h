// The mouth population at a caricature's intensity (paper 5.1 (1)): the thresholds between small,
// medium and large mouths come from "a population of caricatures at the same intensity", i.e. the
// eigenspace's training faces put through the caricature. Caricaturing the 811 training faces at
// run time would need the annotations and take minutes (the merge adjustment at 3x), so the
// statistics are computed once on a grid of intensities (scripts/build-models.sh ->
// models/mouth_population.json) and interpolated for the caricature's own.
//
// Grid: shape intensities S_i x arrangement intensities A_j (both ascending, a full rectangle).
// Entry (i, j) is MouthPopulationOf the training faces made caricatures by MakeCaricature with
// shape = S_i and arrangement = A_j (every other option at its default), the caricatures the
// adjustment could not make sound left out, as `expcap speak` would not speak them either.
//
// Interpolation (PopulationAt): bilinear in (shape, arrangement) over the grid cell holding the
// point, each of the four statistics separately (a mean and a standard deviation of width/IOD,
// the same of thickness/IOD); outside the grid, the nearest grid edge (clamped: an intensity below
// the grid's first or beyond its last gets the edge's population). The shape coordinate is the
// MOUTH's shape intensity (the numerator of width/IOD and thickness/IOD is the mouth; `--part
// mouth=K` moves it), so unequal shape and arrangement intensities are a point inside the
// rectangle, not a special case. The eyes' shape intensity (the IOD's corners) is taken equal to
// the mouth's: a `--part eye=K` different from the mouth's is not represented.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "expcap/base/progress.h"
#include "expcap/caricature/caricature.h"
#include "expcap/caricature/eigenspace.h"
#include "expcap/landmarks/shape.h"
#include "expcap/speech/mouth.h"

namespace expcap::speech {

inline constexpr int kMouthPopulationFormatVersion = 1;

struct MouthPopulationTable {
  std::vector<double> shape;        // ascending shape intensities (the mouth's)
  std::vector<double> arrangement;  // ascending arrangement intensities
  // Row-major: entry (i, j) at i * arrangement.size() + j.
  std::vector<MouthPopulation> entries;
  int training_size = 0;      // faces put through the caricature at every grid point
  std::string provenance;     // where the faces come from
  std::string space;          // the eigenspace's provenance (which caricature made them)
  int format_version = kMouthPopulationFormatVersion;

  const MouthPopulation& At(size_t i, size_t j) const { return entries[i * arrangement.size() + j]; }
  // Throws Error naming what is wrong (a grid not ascending, a size mismatch, a non-finite or
  // non-positive standard deviation, fewer than 2 faces in an entry).
  void Check(const std::string& where) const;
};

// Bilinear interpolation of the table at (mouth shape intensity, arrangement intensity); clamped
// to the grid outside it. The provenance says where it came from ("... at shape 2.5, arrangement 2").
MouthPopulation PopulationAt(const MouthPopulationTable& table, double shape, double arrangement);

// The faces as caricatures at the intensities of `options` (MakeCaricature), those it cannot make or
// leaves broken (the adjustment fails) left out, as `expcap speak` would not speak them either.
// Progress: faces done of faces.
std::vector<landmarks::Shape> PopulationCaricatures(const std::vector<landmarks::Shape>& faces_in_image,
                                                    const caricature::Eigenspace& space,
                                                    const caricature::CaricatureOptions& options,
                                                    const ProgressFn& progress = {});

// Puts every face through caricature::MakeCaricature at every grid point (options: `base` with
// shape/arrangement replaced; per-part intensities cleared) and measures the population there.
// Faces whose caricature fails or stays broken are left out of that entry. Progress: caricatures
// made of faces x grid points.
MouthPopulationTable BuildMouthPopulationTable(const std::vector<landmarks::Shape>& faces_in_image,
                                               const caricature::Eigenspace& space,
                                               const std::vector<double>& shape_grid,
                                               const std::vector<double>& arrangement_grid,
                                               const caricature::CaricatureOptions& base = {},
                                               std::string provenance = {}, const ProgressFn& progress = {});

// {"format": "expcap-mouth-population", "format_version": 1, "provenance", "space", "training_size",
//  "shape": [...], "arrangement": [...], "entries": [{"shape", "arrangement", "count",
//  "width_mean", "width_std", "thickness_mean", "thickness_std"}, ...]} (row-major).
// significant_digits 0: exact (round trip bit-exact); else the statistics rounded to that many.
nlohmann::json MouthPopulationTableToJson(const MouthPopulationTable& table, int significant_digits = 0);
MouthPopulationTable MouthPopulationTableFromJson(const nlohmann::json& j, const std::string& where);
void SaveMouthPopulationTable(const MouthPopulationTable& table, const std::filesystem::path& path,
                              int significant_digits = 0);  // atomic
// Malformed files: one-line Error naming the file and the field.
MouthPopulationTable LoadMouthPopulationTable(const std::filesystem::path& path);
MouthPopulationTable MouthPopulationTableFromText(const std::string& text, const std::string& where);

// The shipped table (models/mouth_population.json: the 811 LFPW training faces through the
// shipped eigenspace), loaded once; throws Error when it cannot be found or read.
const MouthPopulationTable& DefaultMouthPopulationTable();

}  // namespace expcap::speech
