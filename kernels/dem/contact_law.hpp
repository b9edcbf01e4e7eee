// Contact laws: what a law is (the Law concept below), and barchan's one family, Hertz-Mindlin with
// tangential history as LIGGGHTS' `hertz tangential history`, with its three rolling-resistance
// variants (none, EPSD2, CDT). A law serves grain-grain and grain-wall contacts alike; formulas and
// symbols as in docs/physics.md section 2.1 (checked there against LIGGGHTS' source).
#pragma once

#include "base/kokkos_compat.hpp"
#include "base/types.hpp"
#include "base/vec3.hpp"

namespace barchan::kernels::dem {

enum class RollingResistance { none, epsd2, cdt };

// Material constants of one contact pair, computed once on the host (contact_model.hpp).
struct ContactModel {
  real y_eff;               // Y* = 1/[(1-nu1^2)/E1 + (1-nu2^2)/E2]                     [Pa]
  real g_eff;               // G* = 1/[2(2-nu1)(1+nu1)/E1 + 2(2-nu2)(1+nu2)/E2]          [Pa]
  real beta_normal;         // normal damping factor; calibrated so the clamped force gives e
  real beta_tangential;     // LIGGGHTS' beta = ln e / sqrt(ln^2 e + pi^2)
  real friction;            // sliding friction mu
  real rolling_friction;    // rolling friction mu_r
  real damping_normal;      // -2 sqrt(5/6) beta_normal sqrt(2 Y*)                  [Pa^1/2]
  real damping_tangential;  // -2 sqrt(5/6) beta_tangential sqrt(8 G*)              [Pa^1/2]
};

// The geometry and kinematics of one contact, seen from grain i. n points from the partner to i.
struct ContactGeometry {
  Vec3 normal;            // unit vector, partner -> i
  real overlap;           // delta_n > 0                                                     [m]
  real r_eff;             // R* = Ri Rj / (Ri + Rj), Ri for a wall                           [m]
  real m_eff;             // m* = mi mj / (mi + mj), mi for a wall or a fixed grain          [kg]
  real arm_i;             // centre of i to the contact point                               [m]
  real arm_j;             // centre of the partner to the contact point (0 for a wall)       [m]
  Vec3 v_rel;             // vi - vj                                                        [m/s]
  Vec3 omega_i, omega_j;  // [1/s]
};

struct ContactForces {
  Vec3 force_i;       // on i; the partner receives -force_i                               [N]
  Vec3 torque_i;      // on i                                                              [N m]
  Vec3 torque_j;      // on the partner                                                    [N m]
  real normal_force;  // |Fn| >= 0                                                    [N]
};

// The springs a contact keeps from step to step (its slot of the contact history).
struct ContactSprings {
  Vec3 shear;  // tangential spring displacement                                           [m]
  Vec3 roll;   // rolling spring torque                                                  [N m]
};

// The Law concept: contact_forces (contact_forces.hpp) takes a type Law with
//   using Parameters = ...;                // its constants, copied by value into the kernels
//   static constexpr bool rolling_spring;  // whether it reads and writes ContactSprings::roll
//   KOKKOS_FORCEINLINE_FUNCTION static ContactForces forces(const Parameters&, const
//   ContactGeometry&,
//                                                      real dt, ContactSprings&);
// forces() advances the contact's springs by dt and returns the forces on both sides. A new law
// is such a type, and one more case where the engine picks the law (core/dem/grain_forces.cpp).

// Hertz-Mindlin: Fn = kn delta - gamma_n v_n, clamped at 0 (never attractive); Ft = -kt shear -
// gamma_t v_t, capped at mu Fn by rescaling the spring (Coulomb); and the rolling resistance.
template <RollingResistance Rolling>
struct HertzMindlin {
  using Parameters = ContactModel;
  static constexpr bool rolling_spring = Rolling != RollingResistance::none;  // CDT: kept at 0

  KOKKOS_FORCEINLINE_FUNCTION static ContactForces forces(const ContactModel& model,
                                                          const ContactGeometry& c, real dt,
                                                          ContactSprings& springs);
};

template <RollingResistance Rolling>
KOKKOS_FORCEINLINE_FUNCTION ContactForces HertzMindlin<Rolling>::forces(const ContactModel& model,
                                                                        const ContactGeometry& c,
                                                                        real dt,
                                                                        ContactSprings& springs) {
  Vec3& shear = springs.shear;
  Vec3& roll = springs.roll;
  const real sqrt_rd = compat::math::sqrt(c.r_eff * c.overlap);
  const real k_n = real(4) / 3 * model.y_eff * sqrt_rd;
  const real k_t = 8 * model.g_eff * sqrt_rd;  // kt = St = 8 G* sqrt(R* delta)
  // gamma = -2 sqrt(5/6) beta sqrt(S m*) with Sn = 2 Y* sqrt(R* delta), St = kt: both share
  // sqrt(sqrt(R* delta) m*), the rest is in model.damping_normal / damping_tangential.
  const real root = compat::math::sqrt(sqrt_rd * c.m_eff);
  const real gamma_n = model.damping_normal * root;
  const real gamma_t = model.damping_tangential * root;

  const Vec3& n = c.normal;
  const real v_n = dot(c.v_rel, n);  // < 0 while approaching
  real f_n = k_n * c.overlap - gamma_n * v_n;
  if (f_n < 0) f_n = 0;

  // Tangential relative velocity of the two surfaces at the contact point: the rotational part
  // omega x n is already in the tangent plane, so only v_rel's normal part is taken away.
  const Vec3 v_t = c.v_rel - n * v_n - cross(c.omega_i * c.arm_i + c.omega_j * c.arm_j, n);

  // Tangential spring: accumulate, project onto the current tangent plane, cap (Coulomb). The cap
  // compares squares, so a sticking contact (most of a bed's) takes no square root.
  shear += v_t * dt;
  shear -= n * dot(shear, n);
  Vec3 f_t = -(shear * k_t) - v_t * gamma_t;
  const real f_t_max = model.friction * f_n;
  const real f_t_mag2 = dot(f_t, f_t);
  if (f_t_mag2 > f_t_max * f_t_max) {
    f_t = f_t * (f_t_max / compat::math::sqrt(f_t_mag2));  // f_t_mag2 > 0 here
    shear = -(f_t + v_t * gamma_t) * (real(1) / k_t);
  }

  ContactForces out;
  out.normal_force = f_n;
  out.force_i = n * f_n + f_t;
  const Vec3 n_cross_ft = cross(n, f_t);
  out.torque_i = n_cross_ft * (-c.arm_i);
  out.torque_j = n_cross_ft * (-c.arm_j);

  if constexpr (Rolling != RollingResistance::none) {
    Vec3 omega_roll = c.omega_i - c.omega_j;
    omega_roll -= n * dot(omega_roll, n);
    const real torque_max = model.rolling_friction * f_n * c.r_eff;
    if constexpr (Rolling == RollingResistance::epsd2) {
      // Incremental rolling spring kr = kt R*^2, torque capped at mu_r Fn R* (EPSD2).
      const real k_r = k_t * c.r_eff * c.r_eff;
      roll -= omega_roll * (k_r * dt);
      roll -= n * dot(roll, n);
      const real roll_mag = norm(roll);
      if (roll_mag > torque_max) roll = roll * (roll_mag > 0 ? torque_max / roll_mag : real(0));
      out.torque_i += roll;
      out.torque_j -= roll;
    } else {
      // Constant directional torque: mu_r Fn R* against the relative rolling (CDT).
      const real omega_mag = norm(omega_roll);
      if (omega_mag > 0) {
        const Vec3 t = omega_roll * (-torque_max / omega_mag);
        out.torque_i += t;
        out.torque_j -= t;
      }
    }
  }
  return out;
}

}  // namespace barchan::kernels::dem
