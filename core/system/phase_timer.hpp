// Wall-clock time per named phase of the loop (DEM, fluid, projection, output, ...), accumulated
// over a run for summary.json's timing table. With fencing on (run.profile = true) a phase fences
// Kokkos when it ends, so that asynchronous backends (CUDA) charge the work to the phase that
// launched it; off (the default), a phase only reads the clock and never waits for the device, so
// on such backends the split is that of the host's launches. Serial and OpenMP are exact either
// way.
#pragma once

#include "base/kokkos_compat.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <map>
#include <string>

namespace barchan {

class PhaseTimer {
 public:
  struct Totals {
    double seconds = 0;
    long long calls = 0;
  };

  class Scope {
   public:
    Scope(PhaseTimer& owner, std::string name)
        : owner_(owner), name_(std::move(name)), start_(std::chrono::steady_clock::now()) {}
    ~Scope() {
      if (fencing_) compat::fence("barchan::phase_end");
      const std::chrono::duration<double> elapsed = std::chrono::steady_clock::now() - start_;
      Totals& t = owner_.phases_[name_];
      t.seconds += elapsed.count();
      ++t.calls;
    }
    Scope(const Scope&) = delete;
    Scope& operator=(const Scope&) = delete;

   private:
    PhaseTimer& owner_;
    std::string name_;
    std::chrono::steady_clock::time_point start_;
  };

  Scope scope(std::string name) { return Scope(*this, std::move(name)); }
  // For every timer of the process (the run sets it from run.profile before its first step).
  static void set_fencing(bool on) { fencing_ = on; }
  static bool fencing() { return fencing_; }
  const std::map<std::string, Totals>& phases() const { return phases_; }
  double seconds(const std::string& name) const {  // 0 for a phase never entered
    const auto found = phases_.find(name);
    return found == phases_.end() ? 0.0 : found->second.seconds;
  }
  double total_seconds() const {
    double sum = 0;
    for (const auto& [name, t] : phases_) sum += t.seconds;
    return sum;
  }
  // {"name": seconds, ...}: the modules' phase_seconds in summary.json.
  nlohmann::ordered_json seconds_json() const {
    nlohmann::ordered_json j = nlohmann::ordered_json::object();
    for (const auto& [name, t] : phases_) j[name] = t.seconds;
    return j;
  }

  // {"name": {"seconds": s, "calls": n, "fraction": s / total_wall_s}, ...}
  nlohmann::ordered_json to_json(double total_wall_s) const {
    nlohmann::ordered_json j = nlohmann::ordered_json::object();
    for (const auto& [name, t] : phases_)
      j[name] = {{"seconds", t.seconds},
                 {"calls", t.calls},
                 {"fraction", total_wall_s > 0 ? t.seconds / total_wall_s : 0.0}};
    return j;
  }

 private:
  std::map<std::string, Totals> phases_;
  static inline bool fencing_ = false;
};

}  // namespace barchan
