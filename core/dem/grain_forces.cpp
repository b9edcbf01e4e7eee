// The DEM's own force contributions (see grain_forces.hpp): each a thin host-side class around
// its kernel, the kernel's template instance picked once by dispatch().
#include "core/dem/grain_forces.hpp"

#include "base/dispatch.hpp"
#include "kernels/dem/integrate.hpp"

#include <type_traits>

namespace barchan {

using namespace kernels::dem;
using kernels::Vec3;

namespace {

using RollingChoice =
    one_of<RollingResistance::none, RollingResistance::epsd2, RollingResistance::cdt>;

class Gravity final : public GrainForceContribution {
 public:
  explicit Gravity(const Vec3& gravity) : gravity_(gravity) {}
  const char* name() const override { return "gravity"; }
  OverlapReport add_forces(const DemForceState& dem) override {
    reset_forces(dem.grains, gravity_);
    return {};
  }

 private:
  Vec3 gravity_;
};

template <class DragLaw>
class StillWaterForces final : public GrainForceContribution {
 public:
  StillWaterForces(const StillWater& water, const Vec3& gravity)
      : water_(water), gravity_(gravity) {}
  const char* name() const override { return "still_water"; }
  OverlapReport add_forces(const DemForceState& dem) override {
    add_still_water_forces<DragLaw>(dem.grains, water_, gravity_);
    return {};
  }

 private:
  StillWater water_;
  Vec3 gravity_;
};

template <class Law, bool FullList>
class GrainContacts final : public GrainForceContribution {
 public:
  explicit GrainContacts(const typename Law::Parameters& law) : law_(law) {}
  const char* name() const override { return "grain_contacts"; }
  OverlapReport add_forces(const DemForceState& dem) override {
    return pair_forces<Law, FullList>(dem.grains, dem.box, dem.list, dem.history, law_, dem.dt);
  }

 private:
  typename Law::Parameters law_;
};

template <class Law>
class WallContacts final : public GrainForceContribution {
 public:
  explicit WallContacts(const typename Law::Parameters& law) : law_(law) {}
  const char* name() const override { return "wall_contacts"; }
  OverlapReport add_forces(const DemForceState& dem) override {
    return wall_forces<Law>(dem.grains, dem.walls, dem.wall_history, law_, dem.dt);
  }

 private:
  typename Law::Parameters law_;
};

}  // namespace

std::unique_ptr<GrainForceContribution> make_gravity(const Vec3& gravity) {
  return std::make_unique<Gravity>(gravity);
}

std::unique_ptr<GrainForceContribution> make_still_water(StillWaterDrag drag,
                                                         const StillWater& water,
                                                         const Vec3& gravity) {
  using DragChoice = one_of<StillWaterDrag::di_felice, StillWaterDrag::schiller_naumann>;
  return dispatch(
      [&](auto law) -> std::unique_ptr<GrainForceContribution> {
        using Drag = std::conditional_t<decltype(law)::value == StillWaterDrag::di_felice,
                                        kernels::coupling::DiFeliceDrag,
                                        kernels::coupling::SchillerNaumannDrag>;
        return std::make_unique<StillWaterForces<Drag>>(water, gravity);
      },
      DragChoice{drag});
}

std::unique_ptr<GrainForceContribution> make_grain_contacts(RollingResistance rolling,
                                                            bool full_list,
                                                            const ContactModel& model) {
  return dispatch(
      [&](auto rolling_model, auto full) -> std::unique_ptr<GrainForceContribution> {
        using Law = HertzMindlin<decltype(rolling_model)::value>;
        return std::make_unique<GrainContacts<Law, decltype(full)::value>>(model);
      },
      RollingChoice{rolling}, full_list);
}

std::unique_ptr<GrainForceContribution> make_wall_contacts(RollingResistance rolling,
                                                           const ContactModel& model) {
  return dispatch(
      [&](auto rolling_model) -> std::unique_ptr<GrainForceContribution> {
        return std::make_unique<WallContacts<HertzMindlin<decltype(rolling_model)::value>>>(model);
      },
      RollingChoice{rolling});
}

}  // namespace barchan
