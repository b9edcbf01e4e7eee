// GrainDecomposition: where each rank's grains are under a spatial decomposition of the DEM
// (docs/numerics.md, "Spatial decomposition of the DEM"). The x-z plane is cut into columns along
// x and, within each column, into sub-domains along z (y, the bed's height, is never cut). The cuts
// come from the grains' positions, not the box: each column holds about the same number of grains,
// and so does each sub-domain of a column, as a two-level recursive coordinate bisection does. A
// rank owns the grains inside its sub-domain and keeps copies (ghosts) of the other ranks' grains
// within the neighbour reach of it; periodic axes count distances across the seam.
#pragma once

#include "kernels/dem/grains.hpp"

#include <string>
#include <vector>

namespace barchan {

class GrainDecomposition {
 public:
  GrainDecomposition() = default;
  // `ranks` sub-domains of `box` (this rank is parallel::rank()); no cuts until balance().
  GrainDecomposition(const kernels::dem::Box& box, int ranks);

  // New cuts from every rank's owned positions (x[i], z[i]): collective. The first call also
  // picks the columns x rows of sub-domains that minimise the cut area for the grains' extent.
  void balance(const std::vector<double>& x, const std::vector<double>& z);
  bool balanced() const { return !x_cuts_.empty(); }

  int owner(double x, double z) const;  // the rank whose sub-domain holds (x, z)
  // Whether (x, z) lies within `reach` of rank r's sub-domain (across periodic seams too).
  bool near(int r, double x, double z, double reach) const;
  // The other ranks whose sub-domains come within `reach` of rank r's (across periodic seams):
  // every rank that a point of r's sub-domain is near(), so the only ranks its grains can be
  // ghosts on, or move to while they move less than `reach`. Symmetric: s is r's when r is s's.
  std::vector<int> neighbours(int r, double reach) const;

  int ranks() const { return columns_ * rows_; }
  int columns() const { return columns_; }  // along x
  int rows() const { return rows_; }        // along z, within each column
  // Rank r's sub-domain: x_lo, x_hi, z_lo, z_hi [m].
  std::vector<double> sub_domain(int r) const;
  // The grid, then for every rank its sub-domain followed by per_rank[r] (when given).
  std::vector<std::string> describe(const std::vector<std::string>& per_rank = {}) const;

 private:
  kernels::dem::Box box_;
  int columns_ = 1, rows_ = 1;
  std::vector<double> x_cuts_;               // columns + 1 planes, box ends first and last
  std::vector<std::vector<double>> z_cuts_;  // per column: rows + 1 planes
};

// The imbalance of a decomposition: the most grains on one rank over the mean (1 is perfect).
double grain_imbalance(long long owned);  // collective

}  // namespace barchan
