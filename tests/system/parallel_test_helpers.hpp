// Shared by the tests that run at several MPI ranks: a checkpoint written as a run writes one.
#pragma once

#include "core/io/archive.hpp"
#include "core/io/checkpoint.hpp"
#include "core/system/parallel.hpp"

#include <filesystem>

namespace barchan::testing {

// Every rank calls gather() (the collective gathers a decomposed save needs), rank 0 writes
// serialize(archive) to `path`, and every rank waits until the file is whole.
template <class Gather, class Serialize>
void save_checkpoint_on_root(const std::filesystem::path& path, Gather&& gather,
                             Serialize&& serialize) {
  gather();
  if (parallel::is_root()) {
    CheckpointWriter out(path.string());
    Archive a(out);
    serialize(a);
    out.commit();
  }
  parallel::barrier();
}

}  // namespace barchan::testing
