// Drag on one grain in a fluid: Di Felice (1994) and Schiller-Naumann (1933), as docs/physics.md
// section 4 gives them. Each law returns F_d for the slip velocity u_rel = u_f - u_p; the forms
// below are rearranged so that they stay finite as |u_rel| -> 0 (no 1/Re), and they compile for
// every backend.
#pragma once

#include "base/kokkos_compat.hpp"
#include "base/vec3.hpp"

namespace barchan::kernels::coupling {

// Each law gives its coefficient beta(|u|) with F_d = beta u_rel (the slope a semi-implicit drag
// needs) and the force itself.
//
// Di Felice: Re = eps d |u| / nu, Cd = (0.63 + 4.8 / sqrt(Re))^2,
// F = 1/8 Cd rho_f pi d^2 eps^(2 - chi) |u| u, chi = 3.7 - 0.65 exp(-(1.5 - log10 Re)^2 / 2).
// With Cd |u| = (0.63 sqrt|u| + 4.8 sqrt(nu / (eps d)))^2 no term divides by Re.
struct DiFeliceDrag {
  // eps^(2 - chi(Re)), exactly 1 in the single-grain limit eps = 1.
  KOKKOS_INLINE_FUNCTION static real voidage_factor(real eps, real re) {
    if (!(eps < 1 && re > 0)) return 1;
    const real l = real(1.5) - compat::math::log10(re);
    const real chi = real(3.7) - real(0.65) * compat::math::exp(-l * l / 2);
    return compat::math::pow(eps, 2 - chi);
  }
  // beta = scale (0.63 sqrt|u| + viscous_root)^2, split so that the two speed-independent parts can
  // be kept per grain over a fluid step (coupling.hpp): viscous_root = 4.8 sqrt(nu / (eps d)),
  // scale = rho_f pi d^2 eps^(2 - chi) / 8.
  KOKKOS_INLINE_FUNCTION static real viscous_root(real d, real nu, real eps) {
    return real(4.8) * compat::math::sqrt(nu / (eps * d));
  }
  KOKKOS_INLINE_FUNCTION static real scale(real d, real rho_f, real factor) {
    return real(0.125) * rho_f * real(M_PI) * d * d * factor;
  }
  KOKKOS_INLINE_FUNCTION static real coefficient_from_parts(real speed, real root, real scale_) {
    const real sum = real(0.63) * compat::math::sqrt(speed) + root;
    return scale_ * sum * sum;
  }
  // beta with the voidage factor given.
  KOKKOS_INLINE_FUNCTION static real coefficient_with_factor(real speed, real d, real rho_f,
                                                             real nu, real eps, real factor) {
    return coefficient_from_parts(speed, viscous_root(d, nu, eps), scale(d, rho_f, factor));
  }
  KOKKOS_INLINE_FUNCTION static real coefficient(real speed, real d, real rho_f, real nu,
                                                 real eps) {
    return coefficient_with_factor(speed, d, rho_f, nu, eps,
                                   voidage_factor(eps, eps * d * speed / nu));
  }
  KOKKOS_INLINE_FUNCTION static Vec3 force(const Vec3& u_rel, real d, real rho_f, real nu,
                                           real eps) {
    return u_rel * coefficient(norm(u_rel), d, rho_f, nu, eps);
  }
};

// Schiller-Naumann: Cd = 24/Re (1 + 0.15 Re^0.687) for Re < 1000, 0.44 above; a single-grain law
// (eps is not used). Cd |u| = 24 nu/d (1 + 0.15 Re^0.687) below Re = 1000.
struct SchillerNaumannDrag {
  KOKKOS_INLINE_FUNCTION static real coefficient(real speed, real d, real rho_f, real nu,
                                                 real /*eps*/) {
    const real re = d * speed / nu;
    const real cd_speed =
        re < 1000 ? real(24) * nu / d * (1 + real(0.15) * compat::math::pow(re, real(0.687)))
                  : real(0.44) * speed;
    return real(0.125) * cd_speed * rho_f * real(M_PI) * d * d;
  }
  KOKKOS_INLINE_FUNCTION static Vec3 force(const Vec3& u_rel, real d, real rho_f, real nu,
                                           real eps) {
    return u_rel * coefficient(norm(u_rel), d, rho_f, nu, eps);
  }
};

}  // namespace barchan::kernels::coupling
