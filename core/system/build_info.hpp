// What this binary is and what it was built with: version, git hash, build type, Kokkos and its
// backends, precision, MPI, FFT and HDF5. `barchan info` prints it; summary.json embeds it.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <utility>
#include <vector>

namespace barchan {

// Ordered (label, value) rows. Call after Kokkos (and MPI) are initialised.
std::vector<std::pair<std::string, std::string>> build_info();
nlohmann::ordered_json build_info_json();
std::string version_string();  // "barchan 0.1.0 (git abc123)"
// What must be equal for a checkpoint to resume bit for bit: version and git hash, build type,
// compiler, Kokkos version and execution space, precision and FFT library (one line).
std::string checkpoint_build_identity();

}  // namespace barchan
