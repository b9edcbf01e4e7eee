// Stored fluid fields (see fluid_field.hpp).
#include "core/fluid/fluid_field.hpp"

#include "base/errors.hpp"
#include "core/io/output_files.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <utility>
#include <vector>

namespace barchan {

namespace {

constexpr char magic[] = "BARCHAN-FLUID-1\n";
constexpr std::size_t magic_size = sizeof(magic) - 1;

using kernels::fluid::HostVelocity;

struct StoredField {
  std::int64_t nx = 0, ny = 0, nz = 0;
  double lx = 0, ly = 0, lz = 0, time = 0;
  std::vector<double> y_face, u, v, w;  // interior values, (i, j, k) order, k fastest
  std::size_t u_index(std::int64_t i, std::int64_t j, std::int64_t k) const {  // 0-based
    return static_cast<std::size_t>((i * ny + j) * nz + k);
  }
  std::size_t v_index(std::int64_t i, std::int64_t j, std::int64_t k) const {  // j = 0..ny
    return static_cast<std::size_t>((i * (ny + 1) + j) * nz + k);
  }
};

// A damaged or hand-made file is refused with the record and the index of its first bad number:
// the box and the time finite, the box positive, the y faces rising from 0 to ly, every velocity
// value finite.
void check_stored_values(const std::string& path, const StoredField& f) {
  const auto refuse = [&](const std::string& what) {
    throw InputError(fmt::format("{}: stored fluid field {}", path, what));
  };
  const std::pair<const char*, double> box[] = {{"lx", f.lx}, {"ly", f.ly}, {"lz", f.lz}};
  for (const auto& [name, length] : box)
    if (!std::isfinite(length) || !(length > 0))
      refuse(
          fmt::format("has a box length {} = {}, expected a positive finite number", name, length));
  if (!std::isfinite(f.time)) refuse(fmt::format("has a non-finite time {}", f.time));
  const double tolerance = 1e-12 * f.ly;
  for (std::size_t j = 0; j < f.y_face.size(); ++j) {
    const double y = f.y_face[j];
    const bool ordered = j == 0 ? std::abs(y) <= tolerance : y > f.y_face[j - 1];
    if (!std::isfinite(y) || !ordered || y > f.ly + tolerance)
      refuse(
          fmt::format("has y face {} at {}, expected faces rising from 0 to ly = {}", j, y, f.ly));
  }
  const auto check_component = [&](const char* name, const std::vector<double>& values,
                                   std::int64_t faces_y) {
    for (std::size_t n = 0; n < values.size(); ++n)
      if (!std::isfinite(values[n])) {
        const auto k = static_cast<std::int64_t>(n) % f.nz;
        const auto j = static_cast<std::int64_t>(n) / f.nz % faces_y;
        const auto i = static_cast<std::int64_t>(n) / f.nz / faces_y;
        refuse(fmt::format("has a non-finite {} = {} at 0-based (i, j, k) = ({}, {}, {})", name,
                           values[n], i, j, k));
      }
  };
  check_component("u", f.u, f.ny);
  check_component("v", f.v, f.ny + 1);
  check_component("w", f.w, f.ny);
}

StoredField read_stored_field(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(fmt::format("{}: cannot open the stored fluid field", path));
  char head[magic_size];
  in.read(head, magic_size);
  if (!in || std::string(head, magic_size) != magic)
    throw InputError(
        fmt::format("{}: not a barchan fluid field (no '{}' header)", path, "BARCHAN-FLUID-1"));
  StoredField f;
  auto read = [&](void* p, std::size_t bytes, const char* what) {
    in.read(static_cast<char*>(p), static_cast<std::streamsize>(bytes));
    if (!in) throw InputError(fmt::format("{}: stored fluid field truncated in {}", path, what));
  };
  read(&f.nx, 8, "the grid size");
  read(&f.ny, 8, "the grid size");
  read(&f.nz, 8, "the grid size");
  if (f.nx < 1 || f.ny < 2 || f.nz < 1 || f.nx * f.ny * f.nz > (std::int64_t(1) << 34))
    throw InputError(fmt::format("{}: stored fluid field has an impossible grid {} x {} x {}", path,
                                 f.nx, f.ny, f.nz));
  read(&f.lx, 8, "the box");
  read(&f.ly, 8, "the box");
  read(&f.lz, 8, "the box");
  read(&f.time, 8, "the time");
  f.y_face.resize(f.ny + 1);
  read(f.y_face.data(), 8 * f.y_face.size(), "the y faces");
  const std::size_t cells = static_cast<std::size_t>(f.nx * f.ny * f.nz);
  f.u.resize(cells);
  f.v.resize(static_cast<std::size_t>(f.nx * (f.ny + 1) * f.nz));
  f.w.resize(cells);
  read(f.u.data(), 8 * f.u.size(), "u");
  read(f.v.data(), 8 * f.v.size(), "v");
  read(f.w.data(), 8 * f.w.size(), "w");
  if (in.peek() != std::char_traits<char>::eof())
    throw InputError(fmt::format("{}: stored fluid field has data past its end", path));
  check_stored_values(path, f);
  return f;
}

// Linear interpolation weights along a periodic axis with n points at offset + m d (m = 0..n-1):
// the two 0-based neighbours of x and the weight of the upper one.
struct Bracket {
  std::int64_t lo, hi;
  double t;
};
Bracket periodic_bracket(double x, double offset, double d, std::int64_t n) {
  const double s = (x - offset) / d;
  const double base = std::floor(s);
  std::int64_t lo = static_cast<std::int64_t>(base) % n;
  if (lo < 0) lo += n;
  return {lo, (lo + 1) % n, s - base};
}
// Along y, over the sorted points ys (0-based), constant beyond the ends.
Bracket sorted_bracket(double y, const std::vector<double>& ys) {
  const auto n = static_cast<std::int64_t>(ys.size());
  if (y <= ys.front()) return {0, 0, 0};
  if (y >= ys.back()) return {n - 1, n - 1, 0};
  const auto hi = static_cast<std::int64_t>(std::upper_bound(ys.begin(), ys.end(), y) - ys.begin());
  const std::int64_t lo = hi - 1;
  return {lo, hi, (y - ys[lo]) / (ys[hi] - ys[lo])};
}

}  // namespace

void write_fluid_field(const std::string& path, const FluidSolver& solver, const HostVelocity& h) {
  const FluidGrid& grid = solver.grid();
  const auto& s = grid.spec();
  std::string bytes;
  auto put = [&](const void* p, std::size_t n) { bytes.append(static_cast<const char*>(p), n); };
  put(magic, magic_size);
  const std::int64_t n[3] = {s.nx, s.ny, s.nz};
  put(n, sizeof n);
  const double box[4] = {s.lx, s.ly, s.lz, solver.time()};
  put(box, sizeof box);
  put(grid.y_face().data(), 8 * grid.y_face().size());
  auto put_component = [&](const View3D<real>::HostMirror& f, int j_first, int j_last) {
    for (int i = 1; i <= s.nx; ++i)
      for (int j = j_first; j <= j_last; ++j)
        for (int k = 1; k <= s.nz; ++k) {
          const double value = f(i, j, k);
          put(&value, 8);
        }
  };
  put_component(h.u, 1, s.ny);
  put_component(h.v, 0, s.ny);
  put_component(h.w, 1, s.ny);
  write_file_atomically(path, bytes);
}

void load_fluid_field(const std::string& path, FluidSolver& solver) {
  const StoredField f = read_stored_field(path);
  const FluidGrid& grid = solver.grid();
  const auto& s = grid.spec();
  const auto same = [](double a, double b) {
    return std::abs(a - b) <= 1e-12 * std::max(std::abs(a), std::abs(b));
  };
  if (!same(f.lx, s.lx) || !same(f.ly, s.ly) || !same(f.lz, s.lz))
    throw InputError(
        fmt::format("{}: stored fluid field is for a {:g} x {:g} x {:g} m box, the scene's "
                    "domain is {:g} x {:g} x {:g} m",
                    path, f.lx, f.ly, f.lz, s.lx, s.ly, s.lz));
  HostVelocity h = solver.host_velocity();
  bool same_grid = f.nx == s.nx && f.ny == s.ny && f.nz == s.nz;
  for (std::size_t j = 0; same_grid && j < f.y_face.size(); ++j)
    same_grid = std::abs(f.y_face[j] - grid.y_face()[j]) <= 1e-12 * s.ly;
  if (same_grid) {
    for (int i = 1; i <= s.nx; ++i)
      for (int k = 1; k <= s.nz; ++k) {
        for (int j = 1; j <= s.ny; ++j) {
          h.u(i, j, k) = f.u[f.u_index(i - 1, j - 1, k - 1)];
          h.w(i, j, k) = f.w[f.u_index(i - 1, j - 1, k - 1)];
        }
        for (int j = 0; j <= s.ny; ++j) h.v(i, j, k) = f.v[f.v_index(i - 1, j, k - 1)];
      }
  } else {
    // Old sample positions: x and z faces at m d (m = 1..n, i.e. offset d), centres at (m - 1/2) d.
    const double dx = f.lx / f.nx, dz = f.lz / f.nz;
    std::vector<double> y_centre(f.ny);
    for (std::int64_t j = 0; j < f.ny; ++j) y_centre[j] = 0.5 * (f.y_face[j] + f.y_face[j + 1]);
    auto sample = [&](const std::vector<double>& data, bool v_layout, double x_offset,
                      double z_offset, const std::vector<double>& ys, double x, double y,
                      double z) {
      const Bracket bx = periodic_bracket(x, x_offset, dx, f.nx);
      const Bracket bz = periodic_bracket(z, z_offset, dz, f.nz);
      const Bracket by = sorted_bracket(y, ys);
      double sum = 0;
      for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b)
          for (int c = 0; c < 2; ++c) {
            const double weight =
                (a ? bx.t : 1 - bx.t) * (b ? by.t : 1 - by.t) * (c ? bz.t : 1 - bz.t);
            if (weight == 0) continue;
            const std::int64_t i = a ? bx.hi : bx.lo, j = b ? by.hi : by.lo, k = c ? bz.hi : bz.lo;
            sum += weight * data[v_layout ? f.v_index(i, j, k) : f.u_index(i, j, k)];
          }
      return sum;
    };
    const auto& yc = grid.y_centre();
    const auto& yf = grid.y_face();
    const double ndx = s.lx / s.nx, ndz = s.lz / s.nz;
    for (int i = 1; i <= s.nx; ++i)
      for (int k = 1; k <= s.nz; ++k) {
        for (int j = 1; j <= s.ny; ++j) {
          h.u(i, j, k) =
              sample(f.u, false, dx, 0.5 * dz, y_centre, i * ndx, yc[j], (k - 0.5) * ndz);
          h.w(i, j, k) =
              sample(f.w, false, 0.5 * dx, dz, y_centre, (i - 0.5) * ndx, yc[j], k * ndz);
        }
        for (int j = 1; j < s.ny; ++j)
          h.v(i, j, k) = sample(f.v, true, 0.5 * dx, 0.5 * dz, f.y_face, (i - 0.5) * ndx, yf[j],
                                (k - 0.5) * ndz);
      }
  }
  solver.set_velocity(h);
}

}  // namespace barchan
