// Sleeping grains (docs/numerics.md, "Sleeping grains"): a grain that has stayed quiet for a
// window (slow and spinning slowly) is put to sleep. A sleeper is held where it is, as a fixed
// grain is (velocities and inverse masses 0), costs no integration, and its contacts with other
// sleepers and with the walls are not evaluated: both sides are at rest, so those forces are the
// ones they had when the later of the two fell asleep.
// An awake partner's contact with it is evaluated for the awake grain and compared with the force
// the contact carried when it was frozen; a change past the tolerance wakes the sleeper, as does a
// change of its body and fluid forces past the same tolerance. The per-grain state lives here; the
// contact kernel (contact_forces.hpp) and the integration kernel (integrate.hpp) apply the rule.
#pragma once

#include "kernels/dem/grains.hpp"

namespace barchan::kernels::dem {

// SleepState::state: >= 0 awake (the count of consecutive quiet steps), or one of these.
constexpr int just_asleep = -1;  // fell asleep at the end of the last step: its contacts freeze
constexpr int fast_asleep = -2;  // asleep, its frozen forces recorded
KOKKOS_FORCEINLINE_FUNCTION bool is_sleeping(int state) {
  return state < 0;
}

// Per grain, rows moving with the grains (for_each_sleep_field).
struct SleepState {
  IntView state;        // see above
  IntView wake;         // 1: a contact asks this sleeper to wake at the end of the step
  Vec3View rest_force;  // body and fluid forces when it fell asleep [N]
};

template <class Each, class... States>
void for_each_sleep_field(Each&& each, States&... s) {
  each("state", s.state...);
  each("wake", s.wake...);
  each("rest_force", s.rest_force...);
}

// The rule, as the kernels take it.
struct SleepRule {
  real quiet_speed2 = 0;  // (quiet speed)^2: |v|^2 and (|omega| r)^2 below it count as quiet
  int quiet_steps = 1;    // consecutive quiet steps before a grain falls asleep
  // The tolerance on force changes: a sleeper wakes when its body and fluid forces change by
  // more than wake_acceleration x m (its weight times wake_fraction), or a contact's force F0
  // when it froze by more than wake_fraction |F0| + wake_acceleration x m.
  real wake_fraction = 0;
  real wake_acceleration = 0;      // wake_fraction x |g|
  real added_mass_per_volume = 0;  // C_vm rho_f: restores inv_mass at wake-up [kg/m^3]
};

// The inverse masses of a mobile grain, the one formula of set_added_mass and of waking up:
// 1 / (m + C_vm rho_f V) and 1 / I with I = 2/5 m r^2 (solid sphere).
KOKKOS_FORCEINLINE_FUNCTION real inverse_mass_with_added(real mass, real radius,
                                                         real added_per_volume) {
  const real volume = real(4) / 3 * real(M_PI) * radius * radius * radius;
  return 1 / (mass + added_per_volume * volume);
}
KOKKOS_FORCEINLINE_FUNCTION real inverse_inertia(real mass, real radius) {
  return 1 / (real(0.4) * mass * radius * radius);
}

// Sleepers now (a reduction: for reports, not the time loop).
inline int count_sleeping(const SleepState& sleep, int grains) {
  const auto state = sleep.state;
  int n = 0;
  Kokkos::parallel_reduce(
      "dem::count_sleeping", RangePolicy(0, grains),
      KOKKOS_LAMBDA(const int i, int& sum) { sum += is_sleeping(state(i)) ? 1 : 0; }, n);
  return n;
}

}  // namespace barchan::kernels::dem
