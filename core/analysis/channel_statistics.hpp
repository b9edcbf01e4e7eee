// Running plane-and-time averages of the channel flow: U(y), the rms of u, v, w and <u'v'>, and the
// mean wall shear, sampled every few steps and written as fluid_statistics.csv (physical units and
// wall units; perf/channel_profiles.py compares them against the MKM DNS).
#pragma once

#include "core/fluid/fluid_solver.hpp"

#include <string>

namespace barchan {

class Archive;

class ChannelStatistics {
 public:
  explicit ChannelStatistics(const FluidGrid& grid);

  void sample(const FluidSolver& solver);
  long long samples() const { return samples_; }
  // u_tau from the time-averaged wall gradient (the mean of both walls in a closed channel), m/s.
  double friction_velocity(double nu) const;

  // Columns: y, y_plus, U, u_rms, v_rms, w_rms, uv, then U_plus, u_rms_plus, v_rms_plus,
  // w_rms_plus, uv_plus (uv = <u'v'>, negative where momentum flows to the wall). Atomic write.
  void write_csv(const std::string& path, double nu) const;

  // Checkpoint (archive.hpp): the sums and the sample count.
  void serialize(Archive& a);

 private:
  const FluidGrid& grid_;
  View2D<real> sums_;  // (j, moment) of kernels::fluid::add_plane_moments
  long long samples_ = 0;
  double wall_gradient_sum_ = 0;
};

}  // namespace barchan
