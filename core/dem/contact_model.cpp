// Contact model set-up (see contact_model.hpp).
#include "core/dem/contact_model.hpp"

#include <cmath>
#include <stdexcept>

namespace barchan {

double liggghts_damping_factor(double restitution) {
  const double l = std::log(restitution);
  return l / std::sqrt(l * l + M_PI * M_PI);
}

double clamped_hertz_restitution(double beta) {
  // State (xi, u = xi'); the force xi^(3/2) + b xi^(1/4) u is clamped at 0.
  const double b = std::sqrt(5.0) * (-beta);
  const auto accel = [b](double xi, double u) {
    if (xi <= 0) return 0.0;
    const double root = std::sqrt(xi);
    const double f = xi * root + b * std::sqrt(root) * u;  // xi^(3/2) + b xi^(1/4) u
    return f > 0 ? -f : 0.0;
  };
  // The elastic contact lasts 3.22 time units (2 (5/4)^(2/5) times 1.47); ~1.3e4 steps
  // resolve it far beyond the accuracy the calibration needs.
  const double h = 2.5e-4;
  double xi = 0, u = 1;
  for (int step = 0; step < 400000; ++step) {
    const double k1x = u, k1u = accel(xi, u);
    const double k2x = u + 0.5 * h * k1u, k2u = accel(xi + 0.5 * h * k1x, u + 0.5 * h * k1u);
    const double k3x = u + 0.5 * h * k2u, k3u = accel(xi + 0.5 * h * k2x, u + 0.5 * h * k2u);
    const double k4x = u + h * k3u, k4u = accel(xi + h * k3x, u + h * k3u);
    xi += h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
    u += h / 6 * (k1u + 2 * k2u + 2 * k3u + k4u);
    // Separated, or unloaded for good: once the clamped force is zero while moving apart, the
    // spring term only shrinks, so the speed is final.
    if (xi <= 0 || (u < 0 && accel(xi, u) == 0)) return -u;
  }
  throw std::logic_error("clamped_hertz_restitution: the contact did not end");
}

double clamped_hertz_damping_factor(double restitution) {
  if (!(restitution > 0 && restitution <= 1))
    throw std::invalid_argument("restitution must lie in (0, 1]");
  if (restitution == 1) return 0;
  // e(beta) falls monotonically from 1 at beta = 0; bracket, then bisect.
  double hi = 0, lo = -1;
  while (clamped_hertz_restitution(lo) > restitution) lo *= 2;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (clamped_hertz_restitution(mid) > restitution ? hi : lo) = mid;
  }
  return 0.5 * (lo + hi);
}

kernels::dem::ContactModel make_contact_model(const GrainMaterial& a, const GrainMaterial& b,
                                              double restitution, double friction,
                                              double rolling_friction) {
  kernels::dem::ContactModel m{};
  m.y_eff = 1.0 / ((1 - a.poisson_ratio * a.poisson_ratio) / a.young_modulus +
                   (1 - b.poisson_ratio * b.poisson_ratio) / b.young_modulus);
  m.g_eff = 1.0 / (2 * (2 - a.poisson_ratio) * (1 + a.poisson_ratio) / a.young_modulus +
                   2 * (2 - b.poisson_ratio) * (1 + b.poisson_ratio) / b.young_modulus);
  m.beta_normal = clamped_hertz_damping_factor(restitution);
  m.beta_tangential = restitution == 1 ? 0.0 : liggghts_damping_factor(restitution);
  m.friction = friction;
  m.rolling_friction = rolling_friction;
  const double two_sqrt_5_6 = 2 * std::sqrt(5.0 / 6.0);
  m.damping_normal = -two_sqrt_5_6 * m.beta_normal * std::sqrt(2 * m.y_eff);
  m.damping_tangential = -two_sqrt_5_6 * m.beta_tangential * std::sqrt(8 * m.g_eff);
  return m;
}

double rayleigh_time(double radius, const GrainMaterial& m) {
  const double shear_modulus = m.young_modulus / (2 * (1 + m.poisson_ratio));
  return M_PI * radius * std::sqrt(m.density / shear_modulus) / (0.1631 * m.poisson_ratio + 0.8766);
}

double hertz_contact_time(double m_eff, double r_eff, double y_eff, double impact_speed) {
  return 2.87 * std::pow(m_eff * m_eff / (r_eff * y_eff * y_eff * impact_speed), 0.2);
}

}  // namespace barchan
