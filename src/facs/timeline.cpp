#include "physface/facs/timeline.h"

#include <algorithm>

namespace physface {

Real TimelineEvent::weight(Real t) const {
  auto ramp = [&](Real u) {
    u = std::clamp<Real>(u, 0, 1);
    return interpolation == Interpolation::smooth ? u * u * (3 - 2 * u) : u;
  };
  if (t < start) return 0;
  Real w = apex > start ? ramp((t - start) / (apex - start)) : 1.0;
  if (release >= 0 && t >= release) {
    const Real fall = end > release ? ramp((t - release) / (end - release)) : 1.0;
    w *= 1 - fall;
  }
  return w;
}

ControlRequest Timeline::at(Real t) const {
  ControlRequest out;
  Real jaw = 0;
  bool any_jaw = false;
  for (const auto& e : events) {
    const Real w = e.weight(t);
    if (w <= 0) continue;
    for (auto x : e.request.expressions) { x.emphasis *= w; out.expressions.push_back(x); }
    for (auto a : e.request.aus) { a.intensity *= w; out.aus.push_back(a); }
    for (auto m : e.request.muscles) { m.value *= w; out.muscles.push_back(m); }
    if (e.request.jaw_deg) { jaw += w * *e.request.jaw_deg; any_jaw = true; }
  }
  if (any_jaw) out.jaw_deg = jaw;
  return out;
}

}  // namespace physface
