#include "physface/sim/sim_state.h"

#include "sim/tangent_internal.h"

namespace physface {

SimState make_rest_state(const FaceModel& model) {
  SimState s;
  s.x = model.node_rest;
  s.v = Matrix3X::Zero(3, model.n_nodes);
  s.drive_target.resize(3, static_cast<Index>(model.drives.size()));
  for (std::size_t d = 0; d < model.drives.size(); ++d)
    s.drive_target.col(static_cast<Index>(d)) = model.node_rest.col(model.drives[d].node);
  return s;
}

SimScratch make_scratch(const FaceModel& model) {
  SimScratch s;
  const Index n = model.n_nodes;
  for (Matrix3X* m : {&s.f, &s.a0, &s.a1, &s.a2, &s.a3, &s.x1, &s.v1}) m->setZero(3, n);
  s.springs = make_force_buffers(model);
  return s;
}

SimScratch::SimScratch(SimScratch&& o) noexcept
    : f(std::move(o.f)), a0(std::move(o.a0)), a1(std::move(o.a1)), a2(std::move(o.a2)), a3(std::move(o.a3)),
      x1(std::move(o.x1)), v1(std::move(o.v1)), springs(std::move(o.springs)), tangent(o.tangent) {
  o.tangent = nullptr;
}

SimScratch& SimScratch::operator=(SimScratch&& o) noexcept {
  if (this != &o) {
    delete tangent;
    f = std::move(o.f); a0 = std::move(o.a0); a1 = std::move(o.a1); a2 = std::move(o.a2); a3 = std::move(o.a3);
    x1 = std::move(o.x1); v1 = std::move(o.v1); springs = std::move(o.springs);
    tangent = o.tangent;
    o.tangent = nullptr;
  }
  return *this;
}

SimScratch::~SimScratch() { delete tangent; }

}  // namespace physface
