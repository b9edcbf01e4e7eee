// The coupling of a scene: CouplingSettings from the [coupling] section.
#pragma once

#include "core/coupling/coupling.hpp"
#include "core/input/scene.hpp"

namespace barchan {

CouplingSettings coupling_settings_from_scene(const Scene& scene);

}  // namespace barchan
