// In-situ dune morphology: dunes found from where the grains are, tracked over time and measured.
//
// At each call the free grains are binned into a top-view height map (the highest grain top in each
// square cell of the bed). Cells whose top stands at least `min_height` above the channel floor are
// dune cells; their 4-connected components (wrapping across periodic axes) with at least
// `min_grains` grains are the dunes of that instant. A grain belongs to the dune of its cell.
//
// Identity: at the first call each dune takes the name of the pile (origin tag) most of its grains
// came from: with two piles "up" (the smaller initial centroid x) and "down", with one "dune", with
// more "dune_0", "dune_1", ... in x order. Afterwards each dune inherits the name most of its
// grains carried at the previous call, so a dune keeps its name while it exchanges grains with the
// other one. A name claimed by two components goes to the one with more grains (the rest, e.g. a
// detached horn, are not followed); a name left without a component goes to an unfollowed component
// whose grains mostly came from its pile (two dunes that touched and parted); a dune with no
// component is reported absent (zero grains, NaN sizes).
//
// Measures (Lima et al. 2024, section 3 and its Figures 5-7): the displacement C_x, C_z of the
// dune's mass centroid from its initial pile's centroid, its length L (streamwise extent of its
// grains) and width W (spanwise extent), its height H (highest grain top above the floor), its
// mass, and by origin tag: grains it holds that came from another pile, grains of its pile now in
// another dune, and grains of its pile lost at the outlet (the grains of that tag that no longer
// exist: grains leave a run only through an open boundary). Between dunes: each one's centroid
// distance to the nearest other (minimum image on periodic axes), and its celerity, the
// least-squares slope of C_x(t) over a trailing window of rows (unwrapped across a periodic x).
#pragma once

#include "core/dem/grain_set.hpp"

#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

namespace barchan {

class Archive;

struct DuneMapSettings {
  double cell = 0;        // edge of a square top-view cell [m]
  double min_height = 0;  // a dune cell's grain top stands at least this high above the floor [m]
  long long min_grains = 1;  // smaller components are not dunes (loose grains, small patches)
  double floor = 0;          // height of the channel floor [m]
  std::array<double, 3> box_lo{0, 0, 0}, box_hi{1, 1, 1};  // the grains' box [m]
  bool periodic_x = false, periodic_z = true;
  double density = 2500;  // grain density [kg/m^3]
  // The celerity is the least-squares slope of C_x over the rows of the last celerity_window
  // seconds (0: every row since the first) [s].
  double celerity_window = 0;
};

struct DuneMeasure {
  std::string name;                               // "up", "down", "dune", "dune_k"
  int pile_tag = 0;                               // origin tag of the pile it started from
  long long grains = 0;                           // 0: absent at this instant (sizes NaN)
  double mass = 0;                                // [kg]
  double centroid_x = 0, centroid_z = 0;          // mass centroid [m]
  double displacement_x = 0, displacement_z = 0;  // C_x, C_z from the initial pile centroid [m]
  double length = 0, width = 0, height = 0;       // L, W, H [m]
  long long received_from_other_piles = 0;        // grains in it whose origin tag is another pile's
  long long lost_to_other_dunes = 0;              // grains of its pile now in another dune
  long long lost_at_outlet = 0;                   // grains of its pile that have left the run
  double crest_x = 0;                             // x of its highest grain top [m]
  double separation = 0;  // centroid distance to the nearest other dune (NaN: none) [m]
  double celerity = 0;    // dC_x/dt fitted over the celerity window (NaN: under 2 rows) [m/s]
};

// `d` moved into (-period/2, period/2] when the axis is periodic (the minimum image of a separation
// along one axis), unchanged otherwise.
inline double minimal_image(double d, double period, bool periodic) {
  return periodic ? d - period * std::round(d / period) : d;
}

class DuneTracker {
 public:
  // Throws InputError when the settings cannot work (cell or min_height not positive).
  explicit DuneTracker(const DuneMapSettings& settings);

  // The dunes at `time` [s], in the order of their names; the first call fixes names, piles and
  // centroids. Times must increase from call to call (the celerity is fitted over them).
  std::vector<DuneMeasure> measure(const HostGrains& grains, double time);

  // The map of the last measure: per top-view cell (index cx * cells_z + cz, cells of edge
  // settings().cell from box_lo) the index of the dune that holds it in names(), -1 for none.
  const std::vector<int>& cell_dunes() const { return cell_dune_; }
  // And the highest grain top above the floor in each cell (0 where the cell is empty) [m].
  const std::vector<double>& cell_tops() const { return cell_top_; }
  int cells_x() const { return cells_x_; }
  int cells_z() const { return cells_z_; }
  const DuneMapSettings& settings() const { return settings_; }
  long long measures() const { return measures_; }  // calls of measure() so far
  // Per dune, in the order of the measures: its name, initial pile centroid (x, z) and radius.
  const std::vector<std::string>& names() const { return names_; }
  const std::array<double, 2>& origin(int dune) const {
    return origin_[static_cast<std::size_t>(dune)];
  }
  double initial_radius(int dune) const { return initial_radius_[static_cast<std::size_t>(dune)]; }

  // Columns of dunes.csv and one row per dune of `measures` at `time`.
  static std::string csv_header();
  static std::string csv_rows(double time, const std::vector<DuneMeasure>& measures);

  // The tracking state (names, piles, initial centroids and counts, each grain's last dune, the
  // celerity's rows), so a resumed run names and measures its dunes as the uninterrupted one.
  void serialize(Archive& a);

 private:
  struct Component {
    std::vector<std::size_t> members;  // grain rows
    int name = -1;                     // index into names_ (-1: not followed)
  };
  void set_cells();  // the map's extent in cells from the box and the cell size
  // The components and, per map cell, the index of its component in the result (-1: none) and
  // its highest grain top above the floor (-inf where empty).
  std::vector<Component> components(const HostGrains& grains, std::vector<int>& cell_component,
                                    std::vector<double>& top) const;
  DuneMeasure measure_component(const HostGrains& grains, const Component& c, int dune) const;
  void name_initial_dunes(const HostGrains& grains, std::vector<Component>& found);
  void name_by_previous_labels(const HostGrains& grains, std::vector<Component>& found);
  void add_separations(std::vector<DuneMeasure>& dunes) const;
  void add_celerities(double time, std::vector<DuneMeasure>& dunes);

  DuneMapSettings settings_;
  int cells_x_ = 0, cells_z_ = 0;
  bool started_ = false;
  std::vector<std::string> names_;
  std::vector<int> pile_tag_;                  // per name
  std::vector<std::array<double, 2>> origin_;  // initial pile centroid (x, z) per name
  std::vector<long long> initial_count_;       // grains of that pile at the first call
  std::vector<double> initial_radius_;         // that pile's radius (pile_shape.hpp) [m]
  std::vector<int> cell_dune_;                 // the last measure's map (cell_dunes())
  std::vector<double> cell_top_;               // and its heights (cell_tops())
  long long measures_ = 0;
  std::unordered_map<std::int64_t, int> label_of_id_;  // the dune each grain was in last call
  std::vector<std::array<double, 3>> rows_;  // (dune, time, C_x) within the celerity window
};

}  // namespace barchan
