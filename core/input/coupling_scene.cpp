// Scene -> CouplingSettings (see coupling_scene.hpp).
#include "core/input/coupling_scene.hpp"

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
  // The lagged exchange is stable below 2 (docs/numerics.md, "Stability and the implicit drag");
  // 0.5 leaves the margin for the estimate of the rate in a bed of mixed sizes.
  s.drag_number =
      scene.guarded_real("coupling.drag_number", 0.5, "coupling.allow_large_drag_number",
                         "the lagged explicit exchange is unstable above 2");
  return s;
}

}  // namespace barchan
