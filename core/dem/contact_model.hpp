// Host-side set-up of the Hertz-Mindlin contact: effective moduli from the materials, the damping
// factor that makes the clamped (never attractive) normal force return the requested restitution,
// and the time scales the stability guards use (Rayleigh time, Hertz contact time).
#pragma once

#include "kernels/dem/contact_law.hpp"

namespace barchan {

struct GrainMaterial {
  double young_modulus;  // E  [Pa]
  double poisson_ratio;  // nu [-]
  double density;        // rho_p [kg/m^3]
};

// LIGGGHTS' beta(e) = ln e / sqrt(ln^2 e + pi^2): exact for the Hertz spring-dashpot when the force
// may turn attractive at the end of the contact (LIGGGHTS without limitForce).
double liggghts_damping_factor(double restitution);

// The beta for which the same contact with Fn clamped at 0 rebounds with `restitution`. The
// dimensionless contact xi'' = -xi^(3/2) - sqrt(5) (-beta) xi^(1/4) xi', xi(0) = 0, xi'(0) = 1, has
// a rebound speed that depends on beta alone; it is integrated (RK4) and beta found by bisection.
double clamped_hertz_damping_factor(double restitution);

// Rebound speed / impact speed of the clamped dimensionless contact for a given beta.
double clamped_hertz_restitution(double beta);

// The contact model of two materials (Y*, G* of docs/physics.md section 2.1).
kernels::dem::ContactModel make_contact_model(const GrainMaterial& a, const GrainMaterial& b,
                                              double restitution, double friction,
                                              double rolling_friction);

// Rayleigh time t_R = pi r sqrt(rho/G) / (0.1631 nu + 0.8766), G = E / (2 (1 + nu)) [s].
double rayleigh_time(double radius, const GrainMaterial& m);

// Elastic Hertz contact time t_c = 2.87 (m*^2 / (R* Y*^2 v))^(1/5) (Johnson 1985) [s].
double hertz_contact_time(double m_eff, double r_eff, double y_eff, double impact_speed);

}  // namespace barchan
