#include "physface/sim/sim_options.h"

#include <cmath>
#include <sstream>

namespace physface {

namespace {
struct Named { Integrator value; const char* name; };
constexpr Named kIntegrators[] = {
    {Integrator::euler, "euler"},
    {Integrator::explicit_euler, "explicit-euler"},
    {Integrator::symplectic_euler, "symplectic-euler"},
    {Integrator::rk2_midpoint, "rk2-midpoint"},
    {Integrator::rk2_heun, "rk2-heun"},
    {Integrator::rk4, "rk4"},
    {Integrator::implicit_euler, "implicit-euler"},
};
}  // namespace

const char* integrator_name(Integrator integrator) {
  for (const auto& n : kIntegrators)
    if (n.value == integrator) return n.name;
  return "?";
}

bool parse_integrator(const std::string& name, Integrator* out) {
  if (name == "rk2") { *out = Integrator::rk2_midpoint; return true; }
  if (name == "heun") { *out = Integrator::rk2_heun; return true; }
  if (name == "implicit") { *out = Integrator::implicit_euler; return true; }
  for (const auto& n : kIntegrators)
    if (name == n.name) { *out = n.value; return true; }
  return false;
}

std::vector<std::string> integrator_names() {
  std::vector<std::string> names;
  for (const auto& n : kIntegrators) names.emplace_back(n.name);
  return names;
}

int force_evaluations_per_step(Integrator integrator) {
  switch (integrator) {
    case Integrator::rk2_midpoint:
    case Integrator::rk2_heun: return 2;
    case Integrator::rk4: return 4;
    default: return 1;
  }
}

bool SimOptions::is_valid(std::string* why) const {
  std::ostringstream msg;
  if (!(dt > 0) || !std::isfinite(dt)) msg << "dt must be > 0 (got " << dt << ")";
  else if (dt > 10) msg << "dt must be <= 10 (got " << dt << ")";
  else if (!(cg_tolerance > 0 && cg_tolerance < 1)) msg << "cg_tolerance must lie in (0, 1)";
  else if (cg_max_iterations < 1) msg << "cg_max_iterations must be >= 1";
  else if (threads < 1 || threads > kMaxThreads) msg << "threads must lie in 1.." << kMaxThreads << " (got " << threads << ")";
  else if (max_steps < 1) msg << "max_steps must be >= 1 (got " << max_steps << ")";
  if (msg.str().empty()) return true;
  if (why) *why = msg.str();
  return false;
}

const char* equilibrium_solver_name(EquilibriumSolver solver) {
  switch (solver) {
    case EquilibriumSolver::dynamic: return "dynamic";
    case EquilibriumSolver::newton: return "newton";
    case EquilibriumSolver::lbfgs: return "static";
  }
  return "?";
}

bool EquilibriumOptions::is_valid(std::string* why) const {
  std::ostringstream msg;
  if (!(tol_speed > 0)) msg << "tol_speed must be > 0 (got " << tol_speed << ")";
  else if (!(tol_force > 0)) msg << "tol_force must be > 0 (got " << tol_force << ")";
  else if (!(max_time > 0) || !std::isfinite(max_time)) msg << "max_time must be > 0 (got " << max_time << ")";
  else if (check_every < 1) msg << "check_every must be >= 1 (got " << check_every << ")";
  else if (load_steps < 1 || load_steps > 1000) msg << "load_steps must lie in 1..1000 (got " << load_steps << ")";
  else if (!(static_tol_force > 0)) msg << "static_tol_force must be > 0 (got " << static_tol_force << ")";
  if (msg.str().empty()) return true;
  if (why) *why = msg.str();
  return false;
}

}  // namespace physface
