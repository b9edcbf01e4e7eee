// The cadences of cadence.hpp.
#include "core/output/cadence.hpp"

#include <algorithm>
#include <cmath>

namespace barchan {

bool Cadence::due(const RunMoment& now) const {
  if (!enabled()) return false;
  switch (kind_) {
    case Kind::simulated_time:
      // Relative slack so that a time of n * every computed with rounding still reaches mark n.
      return now.time >= static_cast<double>(next_mark_) * every_ * (1 - 1e-12);
    case Kind::steps:
      return now.step > 0 && now.step % static_cast<long long>(every_) == 0;
    case Kind::wall_time:
      return now.wall_s - last_wall_s_ >= every_;
  }
  return false;
}

void Cadence::passed(const RunMoment& now) {
  if (kind_ == Kind::simulated_time && enabled())
    next_mark_ =
        std::max(next_mark_ + 1, static_cast<long long>(std::floor(now.time / every_ + 1e-9)) + 1);
  if (kind_ == Kind::wall_time) last_wall_s_ = now.wall_s;
}

void Cadence::serialize(Archive& a, const std::string& name) {
  if (kind_ == Kind::simulated_time) a.value(name + ".next_mark", next_mark_);
}

}  // namespace barchan
