#pragma once
// The default face scene, loaded once per test process and shared by the tests that settle it.
#include <gtest/gtest.h>

#include "physface/app/session.h"

namespace physface::test {

inline const World& default_face() {
  static World* w = [] {
    auto* world = new World;
    const Status s = load_world("face", {}, world);
    EXPECT_TRUE(s.ok) << s.message;
    return world;
  }();
  return *w;
}

/// The default face with stills settled by the paper's dynamic relaxation (equilibrium.solver =
/// "dynamic"), for tests of the time-stepping path itself.
inline const World& dynamic_face() {
  static World* w = [] {
    auto* world = new World;
    const Status s = load_world("face", {"equilibrium.solver=\"dynamic\""}, world);
    EXPECT_TRUE(s.ok) << s.message;
    return world;
  }();
  return *w;
}

/// The epidermis after settling `world` from rest under `request`, checked: the settle succeeds
/// and no element is inverted.
inline Matrix3X settled_surface(const World& world, const ControlRequest& request) {
  SettleResult res;
  const Status s = settle(world, request, &res);
  EXPECT_TRUE(s.ok) << s.message;
  EXPECT_TRUE(res.summary.usable()) << res.summary.message;
  EXPECT_LT(first_inverted_element(world.model, res.state), 0);
  return surface_positions(world.model, res.state);
}

}  // namespace physface::test
