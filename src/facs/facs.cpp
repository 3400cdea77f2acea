#include "physface/facs/facs.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <sstream>

#include "physface/core/suggest.h"

namespace physface {

const ActionUnit* FacsTable::find_au(int id) const {
  for (const auto& a : aus)
    if (a.id == id) return &a;
  return nullptr;
}

const ExpressionDef* FacsTable::find_expression(const std::string& name) const {
  for (const auto& e : expressions)
    if (e.name == name) return &e;
  return nullptr;
}

std::string FacsTable::au_list() const {
  std::string s;
  for (const auto& a : aus) s += (s.empty() ? "" : ", ") + std::to_string(a.id);
  return s;
}

std::string FacsTable::expression_list() const {
  std::string s;
  for (const auto& e : expressions) s += (s.empty() ? "" : ", ") + e.name;
  return s;
}

namespace {

// a finite number, the whole token; "50%" reads as 0.5, as the panel reads it
bool to_real(std::string s, Real* out) {
  const bool percent = !s.empty() && s.back() == '%';
  if (percent) s.pop_back();
  if (s.empty()) return false;
  char* end = nullptr;
  *out = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || !std::isfinite(*out)) return false;
  if (percent) *out /= 100;
  return true;
}

std::string fmt(Real v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

Status parse_expression_arg(const std::string& text, ControlRequest::Expr* out) {
  const auto colon = text.find(':');
  out->name = text.substr(0, colon);
  out->emphasis = 1;
  if (out->name.empty()) return Status::error("--expression '" + text + "': expected NAME[:EMPHASIS]");
  if (colon != std::string::npos && !to_real(text.substr(colon + 1), &out->emphasis))
    return Status::error("--expression '" + text + "': the emphasis is not a number (or a percentage, 150%)");
  if (out->emphasis < 0 || out->emphasis > kMaxEmphasis)
    return Status::error("--expression '" + text + "': emphasis " + fmt(out->emphasis) + " is out of range [0, " +
                         fmt(kMaxEmphasis) + "]");
  return Status::success();
}

Status parse_au_arg(const std::string& text, ControlRequest::Au* out) {
  const auto colon = text.find(':');
  const std::string id = text.substr(0, colon);
  int value = 0;
  const auto [p, ec] = std::from_chars(id.data(), id.data() + id.size(), value);
  if (id.empty() || ec != std::errc() || p != id.data() + id.size())
    return Status::error("--au '" + text + "': expected N[:INTENSITY] with N an action-unit number");
  out->id = value;
  out->intensity = 1;
  if (colon != std::string::npos && !to_real(text.substr(colon + 1), &out->intensity))
    return Status::error("--au '" + text + "': the intensity is not a number (or a percentage, 50%)");
  if (out->intensity < 0 || out->intensity > kMaxIntensity)
    return Status::error("--au '" + text + "': intensity " + fmt(out->intensity) + " is out of range [0, " +
                         fmt(kMaxIntensity) + "]");
  return Status::success();
}

Status parse_muscle_arg(const std::string& text, ControlRequest::Muscle* out) {
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0) return Status::error("--muscle '" + text + "': expected NAME=C");
  out->name = text.substr(0, eq);
  if (!to_real(text.substr(eq + 1), &out->value))
    return Status::error("--muscle '" + text + "': the contraction is not a number (or a percentage, 50%)");
  if (out->value < 0 || out->value > 1)
    return Status::error("--muscle '" + text + "': contraction " + fmt(out->value) + " is out of range [0, 1]");
  return Status::success();
}

namespace {

Status resolve_request(const MuscleRig& rig, const FacsTable& facs, const ControlRequest& req, Controls* out) {
  Controls c;
  c.contraction.assign(rig.n_muscles(), 0.0);
  Real jaw = 0;
  auto add_au = [&](const ActionUnit& au, Real scale) {
    for (const auto& w : au.muscles) c.contraction[w.muscle] += scale * w.weight;
    jaw += scale * au.jaw_deg;
  };
  for (const auto& e : req.expressions) {
    const ExpressionDef* def = facs.find_expression(e.name);
    if (!def) {
      std::vector<std::string> names;
      for (const auto& x : facs.expressions) names.push_back(x.name);
      return Status::error("unknown expression '" + e.name + "'" + did_you_mean(e.name, names) + " (valid: " +
                           facs.expression_list() + ")");
    }
    if (e.emphasis < 0 || e.emphasis > kMaxEmphasis)
      return Status::error("expression '" + e.name + "': emphasis " + fmt(e.emphasis) + " is out of range [0, " +
                           fmt(kMaxEmphasis) + "]");
    for (const auto& a : def->aus) {
      const ActionUnit* au = facs.find_au(a.au);
      if (au) add_au(*au, e.emphasis * a.intensity);
    }
    for (const auto& w : def->muscles) c.contraction[w.muscle] += e.emphasis * w.weight;
    jaw += e.emphasis * def->jaw_deg;
  }
  for (const auto& a : req.aus) {
    const ActionUnit* au = facs.find_au(a.id);
    if (!au) {
      std::string why;
      for (const auto& [id, reason] : facs.unexpressed)
        if (id == a.id) why = " (AU " + std::to_string(id) + " has no actuator: " + reason + ")";
      // the nearest numbers the table has (an unexpressed AU is told why instead)
      std::string near;
      if (why.empty() && !facs.aus.empty()) {
        int best = 1 << 30;
        for (const auto& x : facs.aus) best = std::min(best, std::abs(x.id - a.id));
        for (const auto& x : facs.aus)
          if (std::abs(x.id - a.id) == best) {
            near += near.empty() ? "; did you mean AU " : " or AU ";
            near += std::to_string(x.id);
            near += " (" + x.name + ")";
          }
        near += "?";
      }
      return Status::error("unknown action unit " + std::to_string(a.id) + why + near + " (valid: " + facs.au_list() + ")");
    }
    if (a.intensity < 0 || a.intensity > kMaxIntensity)
      return Status::error("AU " + std::to_string(a.id) + ": intensity " + fmt(a.intensity) + " is out of range [0, " +
                           fmt(kMaxIntensity) + "]");
    add_au(*au, a.intensity);
  }
  for (const auto& m : req.muscles) {
    const Index i = rig.find(m.name);
    if (i < 0) {
      std::string names;
      for (const auto& n : rig.names) names += (names.empty() ? "" : ", ") + n;
      return Status::error("unknown muscle '" + m.name + "'" + did_you_mean(m.name, rig.names) + " (valid: " + names + ")");
    }
    if (m.value < 0 || m.value > 1)
      return Status::error("muscle '" + m.name + "': contraction " + fmt(m.value) + " is out of range [0, 1]");
    c.contraction[i] += m.value;
  }
  if (req.jaw_deg) {
    if (!rig.jaw.enabled && *req.jaw_deg != 0) return Status::error("this scene has no jaw (--jaw needs a muscle set with [jaw])");
    if (rig.jaw.enabled && (*req.jaw_deg < rig.jaw.min_deg || *req.jaw_deg > rig.jaw.max_deg))
      return Status::error("--jaw " + fmt(*req.jaw_deg) + " is out of range [" + fmt(rig.jaw.min_deg) + ", " +
                           fmt(rig.jaw.max_deg) + "] degrees");
    jaw += *req.jaw_deg;
  }
  // saturation: a blend cannot contract a muscle beyond full, nor open the jaw beyond its range
  for (auto& v : c.contraction) v = std::clamp<Real>(v, 0, 1);
  c.jaw_deg = rig.jaw.enabled ? std::clamp(jaw, rig.jaw.min_deg, rig.jaw.max_deg) : 0.0;
  *out = std::move(c);
  return Status::success();
}

}  // namespace

Status resolve_controls(const MuscleRig& rig, const FacsTable& facs, const ControlRequest& req, Controls* out) {
  Status s = resolve_request(rig, facs, req, out);
  // a name quoted from a script, batch file or panel line may hold a line break: one line still
  if (!s) s.message = one_line(s.message);
  return s;
}

}  // namespace physface
