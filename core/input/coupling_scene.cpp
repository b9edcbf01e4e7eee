// Scene -> CouplingSettings (see coupling_scene.hpp).
#include "core/input/coupling_scene.hpp"

#include "base/errors.hpp"

#include <fmt/format.h>

namespace barchan {

CouplingSettings coupling_settings_from_scene(const Scene& scene) {
  CouplingSettings s;
  s.volume_averaged = scene.text("coupling.formulation") == "volume_averaged";
  s.drag =
      scene.text("coupling.drag") == "di_felice" ? DragLaw::di_felice : DragLaw::schiller_naumann;
  s.voidage = scene.boolean("coupling.voidage");
  s.pressure_force = scene.boolean("coupling.pressure_force");
  s.viscous_force = scene.boolean("coupling.viscous_force");
  s.virtual_mass = scene.boolean("coupling.virtual_mass");
  s.added_mass_coefficient = scene.real("coupling.added_mass_coefficient");
  s.buoyancy = scene.boolean("coupling.buoyancy");
  s.two_way = scene.boolean("coupling.two_way");
  s.implicit_drag = scene.boolean("coupling.implicit_drag");
  s.filter_half_width = scene.real("coupling.filter_half_width");
  s.drag_number = scene.real("coupling.drag_number");
  // The lagged exchange is stable below 2 (docs/numerics.md, "Stability and the implicit drag");
  // 0.5 leaves the margin for the estimate of the rate in a bed of mixed sizes.
  constexpr double drag_number_guard = 0.5;
  if (s.drag_number > drag_number_guard && !scene.boolean("coupling.allow_large_drag_number"))
    throw InputError(fmt::format(
        "{}: coupling.drag_number = {:g} is above {:g} (the lagged explicit exchange is unstable "
        "above 2; coupling.allow_large_drag_number = true runs anyway)",
        scene.origin("coupling.drag_number"), s.drag_number, drag_number_guard));
  return s;
}

}  // namespace barchan
