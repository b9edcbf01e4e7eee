// FluidGrid construction (see fluid_grid.hpp).
#include "core/fluid/fluid_grid.hpp"

#include <cmath>
#include <stdexcept>

namespace barchan {

using kernels::fluid::WallType;

std::vector<double> stretched_y_faces(const FluidGridSpec& spec) {
  const int ny = spec.ny;
  const double g = spec.stretching, L = spec.ly;
  const bool bottom = spec.bottom == WallType::no_slip, top = spec.top == WallType::no_slip;
  if (g > 0 && !bottom && !top)
    throw std::invalid_argument("grid stretching needs a no-slip wall to cluster cells at");
  std::vector<double> y(ny + 1);
  for (int j = 0; j <= ny; ++j) {
    const double s = static_cast<double>(j) / ny;
    if (g == 0)
      y[j] = L * s;
    else if (bottom && top)
      y[j] = 0.5 * L * (1 + std::tanh(g * (2 * s - 1)) / std::tanh(g));
    else if (bottom)
      y[j] = L * (1 - std::tanh(g * (1 - s)) / std::tanh(g));
    else
      y[j] = L * std::tanh(g * s) / std::tanh(g);
  }
  y[0] = 0;
  y[ny] = L;
  return y;
}

FluidGrid::FluidGrid(const FluidGridSpec& spec) : spec_(spec) {
  const int nx = spec.nx, ny = spec.ny, nz = spec.nz;
  if (nx < 1 || ny < 2 || nz < 1)
    throw std::invalid_argument("the fluid grid needs nx, nz >= 1 and ny >= 2");
  y_face_ = stretched_y_faces(spec);
  // Cells 1..ny; ghost cells 0 and ny+1 mirror the first and last cell about the walls.
  dy_cell_.assign(ny + 2, 0);
  y_centre_.assign(ny + 2, 0);
  for (int j = 1; j <= ny; ++j) {
    dy_cell_[j] = y_face_[j] - y_face_[j - 1];
    y_centre_[j] = 0.5 * (y_face_[j] + y_face_[j - 1]);
  }
  dy_cell_[0] = dy_cell_[1];
  dy_cell_[ny + 1] = dy_cell_[ny];
  y_centre_[0] = -y_centre_[1];
  y_centre_[ny + 1] = 2 * spec.ly - y_centre_[ny];

  auto& v = views_;
  v.nx = nx;
  v.ny = ny;
  v.nz = nz;
  v.lx = spec.lx;
  v.ly = spec.ly;
  v.lz = spec.lz;
  v.dx = spec.lx / nx;
  v.dz = spec.lz / nz;
  v.inv_dx = 1 / v.dx;
  v.inv_dz = 1 / v.dz;
  v.bottom = spec.bottom;
  v.top = spec.top;
  v.top_velocity = spec.top_velocity;
  v.first_centre_height = y_centre_[1];
  v.last_centre_depth = spec.ly - y_centre_[ny];
  auto to_device = [](const std::string& label, const std::vector<double>& host) {
    View1D<real> d(label, host.size());
    auto m = Kokkos::create_mirror_view(d);
    for (std::size_t n = 0; n < host.size(); ++n) m(n) = host[n];
    Kokkos::deep_copy(d, m);
    return d;
  };
  std::vector<double> inv_dy(ny + 2), dy_face(ny + 1), inv_dy_face(ny + 1);
  for (int j = 0; j <= ny + 1; ++j) inv_dy[j] = 1 / dy_cell_[j];
  for (int j = 0; j <= ny; ++j) {
    dy_face[j] = y_centre_[j + 1] - y_centre_[j];
    inv_dy_face[j] = 1 / dy_face[j];
  }
  std::vector<double> inv_dy_centres(ny + 2, 0);
  for (int j = 1; j <= ny; ++j) inv_dy_centres[j] = 1 / (y_centre_[j + 1] - y_centre_[j - 1]);
  v.inv_dy_centres = to_device("fluid::inv_dy_centres", inv_dy_centres);
  v.y_centre = to_device("fluid::y_centre", y_centre_);
  v.dy_cell = to_device("fluid::dy_cell", dy_cell_);
  v.inv_dy_cell = to_device("fluid::inv_dy_cell", inv_dy);
  v.y_face = to_device("fluid::y_face", y_face_);
  v.dy_face = to_device("fluid::dy_face", dy_face);
  v.inv_dy_face = to_device("fluid::inv_dy_face", inv_dy_face);
}

}  // namespace barchan
