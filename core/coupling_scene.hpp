// The coupling of a scene: CouplingSettings from the [coupling] section.
#pragma once

#include "core/coupling.hpp"
#include "core/scene.hpp"

namespace barchan {

CouplingSettings coupling_settings_from_scene(const Scene& scene);

}  // namespace barchan
