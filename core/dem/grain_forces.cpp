// The DEM's own force pieces (see grain_forces.hpp): thin host-side classes around their kernels,
// each kernel's template instance picked once by dispatch().
#include "core/dem/grain_forces.hpp"

#include "base/dispatch.hpp"

#include <type_traits>

namespace barchan {

using namespace kernels::dem;
using kernels::Vec3;

namespace {

template <class Law, bool FullList, bool AnyOpen, bool Sleep, class Spring>
class Contacts final : public GrainForceContribution {
 public:
  explicit Contacts(const typename Law::Parameters& law) : law_(law) {}
  const char* name() const override { return "contacts"; }
  void add_forces(const DemForceState& dem) override {
    const auto& history = [&]() -> const ContactHistory<Spring>& {
      if constexpr (std::is_same_v<Spring, float>)
        return dem.float_history;
      else
        return dem.history;
    }();
    contact_forces<Law, FullList, AnyOpen, Sleep>(dem.grains, dem.box, dem.list, history, dem.walls,
                                                  dem.wall_history, law_, dem.dt, dem.guard,
                                                  dem.sleep);
  }

 private:
  typename Law::Parameters law_;
};

}  // namespace

std::unique_ptr<GrainIntegrator> GrainForceContribution::fused_integrator(const Vec3&, bool) const {
  return nullptr;
}

std::unique_ptr<GrainIntegrator> make_integrator(const Vec3& gravity, StillWaterDrag drag,
                                                 const StillWater& water, bool sleep) {
  if (drag == StillWaterDrag::none)
    return dispatch(
        [&](auto sleeping) -> std::unique_ptr<GrainIntegrator> {
          return std::make_unique<Integrator<decltype(sleeping)::value, Weight>>(Weight{gravity});
        },
        sleep);
  using DragChoice = one_of<StillWaterDrag::di_felice, StillWaterDrag::schiller_naumann>;
  return dispatch(
      [&](auto law, auto sleeping) -> std::unique_ptr<GrainIntegrator> {
        using Drag = std::conditional_t<decltype(law)::value == StillWaterDrag::di_felice,
                                        kernels::coupling::DiFeliceDrag,
                                        kernels::coupling::SchillerNaumannDrag>;
        using Body = WeightInStillWater<Drag>;
        return std::make_unique<Integrator<decltype(sleeping)::value, Body>>(Body{gravity, water});
      },
      DragChoice{drag}, sleep);
}

std::unique_ptr<GrainForceContribution> make_contacts(RollingResistance rolling, bool full_list,
                                                      bool any_open, bool float_history, bool sleep,
                                                      const ContactModel& model) {
  using RollingChoice =
      one_of<RollingResistance::none, RollingResistance::epsd2, RollingResistance::cdt>;
  return dispatch(
      [&](auto rolling_model, auto full, auto open, auto narrow,
          auto sleeping) -> std::unique_ptr<GrainForceContribution> {
        using Law = HertzMindlin<decltype(rolling_model)::value>;
        using Spring = std::conditional_t<decltype(narrow)::value, float, double>;
        return std::make_unique<Contacts<Law, decltype(full)::value, decltype(open)::value,
                                         decltype(sleeping)::value, Spring>>(model);
      },
      RollingChoice{rolling}, full_list, any_open, float_history, sleep);
}

}  // namespace barchan
