// The control panel's state machine, the save jobs and the numbered terminal menu. No window,
// no GL context: the front ends (panel_gui.cpp, cmd_panel.cpp) and the tests drive it.
#include "app/panel.h"
#include "app/output_files.h"

#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "physface/io/image_io.h"
#include "physface/io/mesh_io.h"
#include "physface/render/camera.h"

namespace physface {

namespace fs = std::filesystem;

namespace {

// shortest text that reads back to the same double (so an echoed command reproduces the value)
std::string num(Real v) {
  char buf[64];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  if (ec != std::errc()) return std::to_string(v);
  return std::string(buf, end);
}

std::string fixed(Real v, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

std::string sci(Real v) {
  std::ostringstream s;
  s << std::scientific << std::setprecision(2) << v;
  return s.str();
}

// a finite number, the whole token; "30%" reads as 0.3 when percent_ok
bool parse_real(const std::string& token, Real* out, bool percent_ok = false, bool* was_percent = nullptr) {
  std::string t = token;
  bool percent = false;
  if (percent_ok && !t.empty() && t.back() == '%') {
    percent = true;
    t.pop_back();
  }
  if (t.empty() || t.size() > 64) return false;
  // std::from_chars rejects a leading '+'; accept it like strtod does
  const char* b = t.data();
  const char* e = t.data() + t.size();
  if (*b == '+') ++b;
  double v = 0;
  const auto [p, ec] = std::from_chars(b, e, v);
  if (ec != std::errc() || p != e || !std::isfinite(v)) return false;
  // percentages divide by 100: 30/100.0 is the double nearest 0.3, the same as reading "0.3"
  *out = percent ? v / 100.0 : v;
  if (was_percent) *was_percent = percent;
  return true;
}

bool parse_int(const std::string& token, long long lo, long long hi, long long* out) {
  if (token.empty() || token.size() > 18) return false;
  long long v = 0;
  const auto [p, ec] = std::from_chars(token.data(), token.data() + token.size(), v);
  if (ec != std::errc() || p != token.data() + token.size() || v < lo || v > hi) return false;
  *out = v;
  return true;
}

std::string lower(std::string s) {
  for (char& c : s)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  return s;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n\v\f");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n\v\f");
  return s.substr(b, e - b + 1);
}

PanelReply ok(std::string text) { return {true, false, std::move(text)}; }
PanelReply bad(std::string text) { return {false, false, std::move(text)}; }

bool same_controls(const Controls& a, const Controls& b) {
  return a.contraction == b.contraction && a.jaw_deg == b.jaw_deg;
}

// the partner of a paired muscle: ..._left <-> ..._right ("" if none)
std::string partner_name(const std::string& name) {
  auto ends = [&](const std::string& suffix) {
    return name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
  };
  if (ends("_left")) return name.substr(0, name.size() - 5) + "_right";
  if (ends("_right")) return name.substr(0, name.size() - 6) + "_left";
  return "";
}

const char* const kCommands =
    "muscle, jaw, expression, au, emphasis, neutral, list, status, frames, pause, resume, reset, view, orbit, "
    "folder, still, mesh, snapshot, symmetric, key, keys, unkey, take, sync, help, quit";

}  // namespace

std::vector<std::string> split_words(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f') {
      if (!cur.empty()) out.push_back(std::move(cur));
      cur.clear();
    } else {
      cur += c;
    }
  }
  if (!cur.empty()) out.push_back(std::move(cur));
  return out;
}

std::string printable(const std::string& text, std::size_t max) {
  std::string out;
  for (unsigned char c : text) {
    if (out.size() >= max) {
      out += "...";
      break;
    }
    out += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  return out;
}

bool read_bounded_line(std::istream& in, std::string* line, std::size_t max_len, bool* too_long) {
  line->clear();
  *too_long = false;
  bool any = false;
  for (;;) {
    const int c = in.get();
    if (c == std::char_traits<char>::eof()) break;
    any = true;
    if (c == '\n') break;
    if (line->size() < max_len) line->push_back(static_cast<char>(c));
    else *too_long = true;
  }
  if (!line->empty() && line->back() == '\r') line->pop_back();
  return any;
}

// ---------------------------------------------------------------------------------------------
// Saver

Saver::Saver(const World& world, DrawFn draw) : world_(world), draw_(std::move(draw)) {}

PanelReply Saver::run(const SaveJob& job) {
  auto fail = [&](const std::string& why) { return bad(job.path + ": " + why); };
  Image image;
  if (job.kind == SaveJob::Kind::snapshot) {
    if (Status s = draw_(job.state, job.controls, job.view, &image); !s) return fail(s.message);
    if (Status s = write_png(job.path, image); !s) return bad(s.message);
    return ok("wrote " + job.path + " (" + job.state_note + ")");
  }
  Controls c;
  if (Status s = resolve_controls(world_.rig, world_.facs, job.request, &c); !s) return fail(s.message);
  std::string how;
  if (have_cache_ && same_controls(cache_.controls, c)) {
    how = "the equilibrium settled for the previous save";
  } else {
    have_cache_ = false;
    if (Status s = settle(world_, job.request, &cache_); !s) return fail(s.message);
    have_cache_ = true;
    how = "settled from rest in " + std::to_string(cache_.summary.steps) + " steps, " +
          fixed(cache_.summary.wall_seconds, 2) + " s";
  }
  if (!cache_.summary.usable()) return fail("not written: " + cache_.summary.message);
  if (Index e = first_inverted_element(world_.model, cache_.state); e >= 0)
    return fail("not written: " + describe_element(world_.model, e) +
                " is inverted at equilibrium; lower the contractions");
  if (job.kind == SaveJob::Kind::still) {
    if (Status s = draw_(cache_.state, cache_.controls, job.view, &image); !s) return fail(s.message);
    if (Status s = write_png(job.path, image); !s) return bad(s.message);
  } else {
    if (Status s = write_mesh(job.path, surface_positions(world_.model, cache_.state), world_.model.surface.triangles); !s)
      return bad(s.message);
  }
  return ok("wrote " + job.path + " (" + how + ")\n  same as: " + job.equivalent);
}

// ---------------------------------------------------------------------------------------------
// ControlPanel

ControlPanel::ControlPanel(const World& world, PanelOptions options)
    : world_(world), options_(std::move(options)) {
  // (the CLI's 1..1000 steps of the scene's sim.dt, times 4^refine on a refined face)
  options_.steps_per_frame = std::clamp(options_.steps_per_frame, 1, 1000 * 256);
  if (options_.folder.empty()) options_.folder = ".";
  Status s;
  camera_preset(options_.view, Vec3::Zero(), 1.0, &s);
  view_ = s ? options_.view : "frontal";
  if (Status r = resolve_controls(world_.rig, world_.facs, ControlRequest{}, &neutral_); !r) {
    neutral_.contraction.assign(world_.rig.n_muscles(), 0.0);
    neutral_.jaw_deg = 0;
  }
  scratch_ = make_scratch(world_.model);
  reset();
  control_version_ = 0;
}

void ControlPanel::reset() {
  state_ = make_rest_state(world_.model);
  target_ = applied_ = neutral_;
  apply_controls(world_.model, world_.rig, applied_, state_);
  paused_ = diverged_ = false;
  pose_solved_ = false;
  divergence_.clear();
  expression_.clear();
  changed();
}

int ControlPanel::advance(int steps) {
  if (paused_ || diverged_) return 0;
  const FaceModel& m = world_.model;
  const SimOptions& opt = world_.scene.sim;
  if (options_.quasi_static) {
    // the dialed controls at once, and the solve continued from the pose on screen
    if (!same_controls(applied_, target_)) {
      applied_ = target_;
      apply_controls(m, world_.rig, applied_, state_);
      pose_solved_ = false;
    }
    if (pose_solved_) return 0;
    StaticOptions so;
    so.tol_force = world_.scene.equilibrium.static_tol_force;
    so.max_iterations = steps < 0 ? options_.static_iterations_per_frame : steps;
    const StaticSummary sum = solve_static_lbfgs(m, so, state_, scratch_);
    state_.steps += sum.iterations;
    // a stalled line search is as far as the solve gets from here: the pose stands
    pose_solved_ = sum.converged() || sum.iterations < so.max_iterations;
    const WatchdogReport report = check_state(m, opt, world_.scene.watchdog, state_);
    if (!report.ok) {
      diverged_ = true;
      divergence_ = watchdog_message(m, opt, state_, report);
      changed();
    }
    return sum.iterations;
  }
  const int n = steps < 0 ? options_.steps_per_frame : steps;
  // the same ramp rate as settle(): a full contraction takes ramp_time to arrive
  const Real ramp = world_.scene.equilibrium.ramp_time;
  const Real rate = ramp > opt.dt ? opt.dt / ramp : 1.0;
  const Real jaw_rate = world_.rig.jaw.enabled ? rate * std::max<Real>(world_.rig.jaw.max_deg - world_.rig.jaw.min_deg, 1) : 0;
  auto approach = [](Real cur, Real goal, Real max_delta) {
    if (goal > cur) return std::min(goal, cur + max_delta);
    return std::max(goal, cur - max_delta);
  };
  for (int k = 0; k < n; ++k) {
    if (!same_controls(applied_, target_)) {
      for (std::size_t i = 0; i < applied_.contraction.size(); ++i)
        applied_.contraction[i] = approach(applied_.contraction[i], target_.contraction[i], rate);
      applied_.jaw_deg = approach(applied_.jaw_deg, target_.jaw_deg, jaw_rate);
      apply_controls(m, world_.rig, applied_, state_);
    }
    step(m, opt, state_, scratch_);
  }
  const WatchdogReport report = check_state(m, opt, world_.scene.watchdog, state_);
  if (!report.ok) {
    diverged_ = true;
    divergence_ = watchdog_message(m, opt, state_, report);
    changed();
  }
  return n;
}

Residual ControlPanel::live_residual() { return residual(world_.model, state_, scratch_); }

bool ControlPanel::live_settled() {
  if (options_.quasi_static) return same_controls(applied_, target_) && pose_solved_;
  const Residual r = live_residual();
  const EquilibriumOptions& eq = world_.scene.equilibrium;
  return same_controls(applied_, target_) && r.max_speed <= eq.tol_speed && r.max_force <= eq.tol_force;
}

ControlRequest ControlPanel::request() const {
  ControlRequest r;
  if (!expression_.empty()) {
    r.expressions.push_back({expression_, emphasis_});
    return r;
  }
  for (Index i = 0; i < world_.rig.n_muscles(); ++i)
    if (target_.contraction[i] != 0) r.muscles.push_back({world_.rig.names[i], target_.contraction[i]});
  if (target_.jaw_deg != 0) r.jaw_deg = target_.jaw_deg;
  return r;
}

std::string ControlPanel::request_options() const {
  std::string s;
  const ControlRequest r = request();
  for (const auto& e : r.expressions) s += " --expression " + e.name + ":" + num(e.emphasis);
  for (const auto& m : r.muscles) s += " --muscle " + m.name + "=" + num(m.value);
  if (r.jaw_deg) s += " --jaw " + num(*r.jaw_deg);
  return s.empty() ? s : s.substr(1);
}

std::vector<SaveJob> ControlPanel::take_jobs() {
  std::vector<SaveJob> out;
  out.swap(jobs_);
  return out;
}

Index ControlPanel::find_muscle(const std::string& token) const {
  const MuscleRig& rig = world_.rig;
  if (Index i = rig.find(token); i >= 0) return i;
  if (Index i = rig.find(lower(token)); i >= 0) return i;
  long long n = 0;
  if (parse_int(token, 1, rig.n_muscles(), &n)) return static_cast<Index>(n - 1);
  return -1;
}

std::string ControlPanel::muscle_choices() const {
  std::string names;
  for (const auto& n : world_.rig.names) names += (names.empty() ? "" : ", ") + n;
  return "a name (" + names + ") or a number 1.." + std::to_string(world_.rig.n_muscles()) + " from 'list'";
}

std::string ControlPanel::help_text() const {
  const JawSpec& jaw = world_.rig.jaw;
  std::ostringstream s;
  s << "commands (one per line):\n"
    << "  muscle NAME|N VALUE    set a muscle's contraction, 0..1 or 0%..100% (also NAME=VALUE)\n"
    << "  jaw DEGREES            set the jaw rotation"
    << (jaw.enabled ? ", " + num(jaw.min_deg) + ".." + num(jaw.max_deg) : std::string(" (this scene has no jaw)")) << "\n"
    << "  expression NAME [E]    set every muscle and the jaw to an expression at emphasis E (0..2)\n"
    << "                         expressions: " << world_.facs.expression_list() << "\n"
    << "  au N [I]               layer action unit N at intensity I (0..2, default 1) on the current\n"
    << "                         controls: its muscles (and the jaw) take its values, the rest keep\n"
    << "                         theirs (au 43: the eyes close over a smile); AUs: " << world_.facs.au_list() << "\n"
    << "  emphasis E             the emphasis for expressions, 0..2 (re-applies the active one)\n"
    << "  neutral                every muscle 0 and the jaw at rest: the face relaxes\n"
    << "  list                   the contractions and the equivalent physface render options\n"
    << "  status                 simulated time, residual and state of the live simulation\n"
    << "  frames N               simulate N displayed frames (" << options_.steps_per_frame << " steps each)\n"
    << "  pause | resume         stop or restart the live simulation\n"
    << "  reset                  rest state and neutral controls (after a divergence)\n"
    << "  view frontal|oblique|AZ,EL   the camera; orbit DAZ DEL turns it by degrees\n"
    << "  folder DIR             where saves go (created if missing); now " << options_.folder << "\n"
    << "  still [FILE.png]       settle from rest as physface render does, save the still\n"
    << "  mesh [FILE.obj]        settle as physface equilibrium does, save the epidermis (.obj .ply .stl)\n"
    << "  snapshot [FILE.png]    save the live state as it is now, not settled\n"
    << "  symmetric on|off       setting one side's muscle sets its partner too\n"
    << "  key [SECONDS]          key the current controls at a time of the take (default: 1 s after the last key)\n"
    << "  keys | unkey [SECONDS] list the take's keys | remove the last key (or the one at SECONDS)\n"
    << "  take [FILE.toml]       save the take as an animation script: physface animate plays it back\n"
    << "  sync                   wait until the saves in progress are written\n"
    << "  help                   this list;  quit  ends the session (after pending saves)";
  return s.str();
}

PanelReply ControlPanel::execute(const std::string& raw) {
  const std::string line = trim(raw);
  if (line.empty() || line[0] == '#') return ok("");
  std::vector<std::string> w = split_words(line);
  const std::string cmd = lower(w[0]);
  std::vector<std::string> args(w.begin() + 1, w.end());
  if (cmd == "muscle" || cmd == "m") return cmd_muscle(args);
  if (cmd == "jaw" || cmd == "j") return cmd_jaw(args);
  if (cmd == "expression" || cmd == "e") return cmd_expression(args);
  if (cmd == "emphasis") return cmd_emphasis(args);
  if (cmd == "au") return cmd_au(args);
  if (cmd == "neutral" && args.empty()) {
    target_ = neutral_;
    expression_.clear();
    changed();
    return ok("neutral: every muscle 0, jaw " + num(neutral_.jaw_deg) + " deg");
  }
  if (cmd == "list" && args.empty()) return list();
  if (cmd == "status" && args.empty()) return status();
  if (cmd == "frames" || cmd == "f") return cmd_frames(args);
  if ((cmd == "pause" || cmd == "resume" || cmd == "toggle") && args.empty()) {
    paused_ = cmd == "pause" ? true : cmd == "resume" ? false : !paused_;
    changed();
    return ok(paused_ ? "paused" : "running");
  }
  if (cmd == "reset" && args.empty()) {
    reset();
    return ok("reset: rest state, neutral controls");
  }
  if (cmd == "view" || cmd == "v") return cmd_view(args);
  if (cmd == "orbit") return cmd_orbit(args);
  if (cmd == "folder") return cmd_folder(args);
  if (cmd == "still" || cmd == "s") return cmd_save(SaveJob::Kind::still, args);
  if (cmd == "mesh") return cmd_save(SaveJob::Kind::mesh, args);
  if (cmd == "snapshot") return cmd_save(SaveJob::Kind::snapshot, args);
  if (cmd == "symmetric") return cmd_symmetric(args);
  if (cmd == "key") return cmd_key(args);
  if (cmd == "keys" && args.empty()) return list_keys();
  if (cmd == "unkey") return cmd_unkey(args);
  if (cmd == "take") return cmd_take(args);
  if (cmd == "sync" && args.empty()) return ok("");
  if ((cmd == "help" || cmd == "h" || cmd == "?") && args.empty()) return ok(help_text());
  if ((cmd == "quit" || cmd == "exit" || cmd == "q") && args.empty()) return {true, true, "bye"};
  // NAME=VALUE on its own sets a muscle
  if (w.size() == 1 && w[0].find('=') != std::string::npos && w[0][0] != '=') return cmd_muscle(w);
  const bool known = (", " + std::string(kCommands) + ",").find(", " + cmd + ",") != std::string::npos;
  if (known) return bad("'" + printable(line) + "': wrong arguments for " + cmd + "; type help for the forms");
  return bad("unknown command '" + printable(w[0], 40) + "'. Commands: " + kCommands + " (help explains them)");
}

PanelReply ControlPanel::cmd_muscle(const std::vector<std::string>& in) {
  std::vector<std::string> a = in;
  if (a.size() == 1 && a[0].find('=') != std::string::npos) {
    const auto eq = a[0].find('=');
    a = {a[0].substr(0, eq), a[0].substr(eq + 1)};
  }
  if (world_.rig.n_muscles() == 0) return bad("this scene has no muscles");
  if (a.size() != 2) return bad("usage: muscle NAME VALUE (or NAME=VALUE), VALUE 0..1 or 0%..100%");
  const Index i = find_muscle(a[0]);
  if (i < 0) return bad("unknown muscle '" + printable(a[0], 40) + "': give " + muscle_choices());
  Real v = 0;
  if (!parse_real(a[1], &v, true))
    return bad("muscle " + world_.rig.names[i] + ": '" + printable(a[1], 20) + "' is not a number; give 0..1 or 0%..100%");
  if (v < 0 || v > 1)
    return bad("muscle " + world_.rig.names[i] + ": " + printable(a[1], 20) + " is out of range; give 0..1 or 0%..100%");
  target_.contraction[i] = v;
  std::string text = world_.rig.names[i] + " = " + num(v);
  if (symmetric_) {
    const Index j = world_.rig.find(partner_name(world_.rig.names[i]));
    if (j >= 0) {
      target_.contraction[j] = v;
      text += ", " + world_.rig.names[j] + " = " + num(v);
    }
  }
  expression_.clear();
  changed();
  return ok(text);
}

PanelReply ControlPanel::cmd_jaw(const std::vector<std::string>& a) {
  const JawSpec& jaw = world_.rig.jaw;
  if (!jaw.enabled) return bad("this scene has no jaw");
  const std::string range = num(jaw.min_deg) + ".." + num(jaw.max_deg) + " degrees";
  if (a.size() != 1) return bad("usage: jaw DEGREES, " + range);
  Real v = 0;
  if (!parse_real(a[0], &v)) return bad("jaw: '" + printable(a[0], 20) + "' is not a number; give " + range);
  if (v < jaw.min_deg || v > jaw.max_deg) return bad("jaw: " + printable(a[0], 20) + " is out of range; give " + range);
  target_.jaw_deg = v;
  expression_.clear();
  changed();
  return ok("jaw = " + num(v) + " deg");
}

PanelReply ControlPanel::cmd_expression(const std::vector<std::string>& a) {
  const std::string choices = world_.facs.expression_list();
  if (a.empty() || a.size() > 2) return bad("usage: expression NAME [EMPHASIS 0..2]; expressions: " + choices);
  const std::string name = lower(a[0]);
  if (!world_.facs.find_expression(name))
    return bad("unknown expression '" + printable(a[0], 40) + "'; give one of: " + (choices.empty() ? "(none in this scene)" : choices));
  Real e = emphasis_;
  if (a.size() == 2) {
    if (!parse_real(a[1], &e, true)) return bad("emphasis '" + printable(a[1], 20) + "' is not a number; give 0..2");
    if (e < 0 || e > kMaxEmphasis) return bad("emphasis " + printable(a[1], 20) + " is out of range; give 0..2");
  }
  ControlRequest r;
  r.expressions.push_back({name, e});
  Controls c;
  if (Status s = resolve_controls(world_.rig, world_.facs, r, &c); !s) return bad(s.message);
  target_ = c;
  emphasis_ = e;
  expression_ = name;
  changed();
  return ok(name + " at emphasis " + num(e));
}

PanelReply ControlPanel::cmd_au(const std::vector<std::string>& a) {
  const std::string choices = world_.facs.au_list();
  if (a.empty() || a.size() > 2) return bad("usage: au N [INTENSITY 0..2]; action units: " + choices);
  Real id = 0;
  if (!parse_real(a[0], &id) || id != std::floor(id) || id < 1 || id > 100)
    return bad("au: '" + printable(a[0], 20) + "' is not an action unit number; give one of: " + choices);
  Real intensity = 1.0;
  if (a.size() == 2) {
    if (!parse_real(a[1], &intensity, true)) return bad("intensity '" + printable(a[1], 20) + "' is not a number; give 0..2");
    if (intensity < 0 || intensity > kMaxIntensity) return bad("intensity " + printable(a[1], 20) + " is out of range; give 0..2");
  }
  ControlRequest r;
  r.aus.push_back({static_cast<int>(id), intensity});
  Controls c;
  if (Status s = resolve_controls(world_.rig, world_.facs, r, &c); !s) return bad(s.message);
  const ActionUnit* au = world_.facs.find_au(static_cast<int>(id));
  for (const MuscleWeight& m : au->muscles) target_.contraction[static_cast<std::size_t>(m.muscle)] = c.contraction[static_cast<std::size_t>(m.muscle)];
  if (au->jaw_deg != 0) target_.jaw_deg = c.jaw_deg;
  expression_.clear();
  changed();
  return ok("AU " + std::to_string(au->id) + " (" + au->name + ") at intensity " + num(intensity) + " on the current controls");
}

PanelReply ControlPanel::cmd_emphasis(const std::vector<std::string>& a) {
  Real e = 0;
  if (a.size() != 1) return bad("usage: emphasis E, 0..2 (or 0%..200%)");
  if (!parse_real(a[0], &e, true)) return bad("emphasis '" + printable(a[0], 20) + "' is not a number; give 0..2");
  if (e < 0 || e > kMaxEmphasis) return bad("emphasis " + printable(a[0], 20) + " is out of range; give 0..2");
  emphasis_ = e;
  if (!expression_.empty()) return cmd_expression({expression_, num(e)});
  changed();
  return ok("emphasis = " + num(e) + " (for the next expression)");
}

PanelReply ControlPanel::cmd_view(const std::vector<std::string>& a) {
  if (a.size() != 1) return bad("usage: view frontal | oblique | AZ,EL (degrees)");
  Status s;
  camera_preset(a[0], Vec3::Zero(), 1.0, &s);
  if (!s) return bad("view '" + printable(a[0], 30) + "': give frontal, oblique or AZ,EL in degrees, e.g. 20,5");
  view_ = lower(a[0]);
  ++view_version_;
  return ok("view " + view_);
}

PanelReply ControlPanel::cmd_orbit(const std::vector<std::string>& a) {
  Real daz = 0, del = 0;
  if (a.size() != 2 || !parse_real(a[0], &daz) || !parse_real(a[1], &del) || std::abs(daz) > 360 || std::abs(del) > 180)
    return bad("usage: orbit DAZ DEL (degrees, |DAZ| <= 360, |DEL| <= 180)");
  Status s;
  const Camera c = camera_preset(view_, Vec3::Zero(), 1.0, &s);
  Real az = std::round(c.azimuth_deg + daz);
  while (az > 180) az -= 360;
  while (az <= -180) az += 360;
  const Real el = std::clamp<Real>(std::round(c.elevation_deg + del), -80, 80);
  view_ = az == 0 && el == 0 ? "frontal" : num(az) + "," + num(el);
  ++view_version_;
  return ok("view " + view_);
}

PanelReply ControlPanel::cmd_frames(const std::vector<std::string>& a) {
  long long n = 0;
  if (a.size() != 1 || !parse_int(a[0], 1, 100000, &n)) return bad("usage: frames N, 1..100000");
  if (options_.defer_frames) {
    pending_frames_ = static_cast<int>(n);
    return ok("");
  }
  long long done = 0;
  if (!paused_)
    for (; done < n && !diverged_; ++done) advance();
  PanelReply r = status();
  if (paused_) r.text = "paused: nothing simulated (resume first)\n" + r.text;
  else r.text = "simulated " + std::to_string(done) + " frames\n" + r.text;
  r.ok = !diverged_;
  return r;
}

PanelReply ControlPanel::cmd_folder(const std::vector<std::string>& a) {
  if (a.size() != 1) return bad("usage: folder DIR (no spaces)");
  std::error_code ec;
  fs::create_directories(a[0], ec);
  if (!fs::is_directory(a[0], ec)) return bad("folder " + printable(a[0]) + ": cannot create it");
  if (access(a[0].c_str(), W_OK) != 0) return bad("folder " + printable(a[0]) + ": not writable");
  options_.folder = a[0];
  return ok("saving into " + options_.folder);
}

PanelReply ControlPanel::cmd_symmetric(const std::vector<std::string>& a) {
  if (a.size() != 1 || (lower(a[0]) != "on" && lower(a[0]) != "off")) return bad("usage: symmetric on|off");
  symmetric_ = lower(a[0]) == "on";
  changed();
  return ok(std::string("symmetric ") + (symmetric_ ? "on" : "off"));
}

std::string ControlPanel::next_free_name(const std::string& stem, const std::string& ext) const {
  for (int k = 1; k < 100000; ++k) {
    std::ostringstream s;
    s << stem << "_" << std::setw(3) << std::setfill('0') << k << ext;
    const std::string path = (fs::path(options_.folder) / s.str()).string();
    std::error_code ec;
    if (fs::exists(path, ec) || std::find(names_given_.begin(), names_given_.end(), path) != names_given_.end()) continue;
    names_given_.push_back(path);
    return s.str();
  }
  return stem + ext;
}

Status ControlPanel::resolve_path(const std::string& name, const std::string& stem,
                                  const std::vector<std::string>& allowed, std::string* path) const {
  fs::path p = name.empty() ? fs::path(next_free_name(stem, allowed.front())) : fs::path(name);
  if (p.is_relative()) p = fs::path(options_.folder) / p;
  std::string ext = lower(p.extension().string());
  if (std::find(allowed.begin(), allowed.end(), ext) == allowed.end()) {
    std::string list;
    for (const auto& e : allowed) list += (list.empty() ? "" : ", ") + e;
    return Status::error(printable(p.string()) + ": the file must end in " + list);
  }
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return Status::error(printable(p.string()) + ": the directory " + dir.string() + " does not exist");
  if (access(dir.c_str(), W_OK) != 0) return Status::error(printable(p.string()) + ": the directory " + dir.string() + " is not writable");
  *path = p.string();
  return Status::success();
}

PanelReply ControlPanel::cmd_key(const std::vector<std::string>& a) {
  if (a.size() > 1) return bad("usage: key [SECONDS]");
  Real t = keys_.empty() ? 0.0 : keys_.back().time + 1.0;
  if (!a.empty() && (!parse_real(a[0], &t) || t < 0 || t > 3600))
    return bad("key: '" + printable(a[0], 20) + "' is not a time in 0..3600 seconds");
  Key k{t, target_};
  auto at = std::lower_bound(keys_.begin(), keys_.end(), t, [](const Key& x, Real v) { return x.time < v; });
  const bool replaced = at != keys_.end() && at->time == t;
  if (replaced) *at = k;
  else keys_.insert(at, k);
  int contracted = 0;
  for (Real c : target_.contraction) contracted += c > 0;
  std::string text = replaced ? "key at " : "keyed at ";
  text += num(t) + " s: " + std::to_string(contracted) + " muscles contracted, jaw " + num(target_.jaw_deg) + " deg (" +
          std::to_string(keys_.size()) + (keys_.size() == 1 ? " key)" : " keys)");
  return ok(text);
}

PanelReply ControlPanel::cmd_unkey(const std::vector<std::string>& a) {
  if (a.size() > 1) return bad("usage: unkey [SECONDS]");
  if (keys_.empty()) return bad("unkey: the take has no keys");
  if (a.empty()) {
    const Real t = keys_.back().time;
    keys_.pop_back();
    return ok("removed the key at " + num(t) + " s");
  }
  Real t = 0;
  if (!parse_real(a[0], &t)) return bad("unkey: '" + printable(a[0], 20) + "' is not a time");
  for (auto it = keys_.begin(); it != keys_.end(); ++it)
    if (it->time == t) {
      keys_.erase(it);
      return ok("removed the key at " + num(t) + " s");
    }
  return bad("unkey: no key at " + num(t) + " s (keys lists them)");
}

PanelReply ControlPanel::list_keys() const {
  if (keys_.empty()) return ok("the take has no keys (key [SECONDS] adds one)");
  std::ostringstream s;
  for (const Key& k : keys_) {
    std::string contracted;
    for (Index i = 0; i < world_.rig.n_muscles(); ++i)
      if (k.controls.contraction[static_cast<std::size_t>(i)] > 0) {
        if (!contracted.empty()) contracted += ' ';
        contracted += world_.rig.names[static_cast<std::size_t>(i)];
        contracted += '=';
        contracted += fixed(k.controls.contraction[static_cast<std::size_t>(i)], 2);
      }
    s << "  " << std::setw(7) << fixed(k.time, 2) << " s  jaw " << fixed(k.controls.jaw_deg, 1) << "  "
      << (contracted.empty() ? "(neutral)" : contracted) << "\n";
  }
  std::string text = s.str();
  text.pop_back();
  return ok(text);
}

std::string ControlPanel::take_script() const {
  // each control runs through its keyed values linearly: one "hat" event per key and control, rising
  // from the previous key's time and falling to the next's, so at a key time exactly that key's
  // value holds and between keys the two neighbours blend linearly; before the first key its values
  // hold, after the last the last's. Values as exact decimals (%.17g): the doubles come back.
  auto exact = [](Real v) {
    char text[40];
    std::snprintf(text, sizeof text, "%.17g", v);
    std::string s = text;
    if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
    return s;
  };
  std::ostringstream s;
  const Real duration = keys_.empty() ? 0.0 : keys_.back().time;
  s << "# a take recorded in physface panel: " << keys_.size() << " keys; play it back with\n"
    << "#   physface animate --script THIS.toml -o take.mp4 --dynamics quasi-static\n"
    << "[script]\nduration = " << exact(std::max<Real>(duration, 1e-3)) << "\nframe_every = 5\n";
  const Index n_channels = world_.rig.n_muscles() + (world_.rig.jaw.enabled ? 1 : 0);
  for (Index ch = 0; ch < n_channels; ++ch) {
    const bool jaw = ch == world_.rig.n_muscles();
    for (std::size_t i = 0; i < keys_.size(); ++i) {
      const Real v = jaw ? keys_[i].controls.jaw_deg : keys_[i].controls.contraction[static_cast<std::size_t>(ch)];
      if (v == 0) continue;
      s << "\n[[event]]\n";
      if (jaw) s << "jaw = " << exact(v) << "\n";
      else s << "muscle = \"" << world_.rig.names[static_cast<std::size_t>(ch)] << "\"\nvalue = " << exact(v) << "\n";
      s << "start = " << exact(i == 0 ? 0.0 : keys_[i - 1].time) << "\napex = " << exact(i == 0 ? 0.0 : keys_[i].time) << "\n";
      if (i + 1 < keys_.size()) s << "release = " << exact(keys_[i].time) << "\nend = " << exact(keys_[i + 1].time) << "\n";
      s << "interpolation = \"linear\"\n";
    }
  }
  return s.str();
}

PanelReply ControlPanel::cmd_take(const std::vector<std::string>& a) {
  if (a.size() > 1) return bad("usage: take [FILE.toml] (no spaces)");
  if (keys_.empty()) return bad("take: no keys yet (key [SECONDS] keys the current controls)");
  std::string path;
  if (Status s = resolve_path(a.empty() ? "" : a[0], "take", {".toml"}, &path); !s) return bad(s.message);
  if (Status s = write_text_file(path, take_script()); !s) return bad(s.message);
  return ok("wrote the take " + path + ": " + std::to_string(keys_.size()) + " keys over " + num(keys_.back().time) +
            " s; play it: physface animate --script " + path + " -o take.mp4 --dynamics quasi-static");
}

PanelReply ControlPanel::cmd_save(SaveJob::Kind kind, const std::vector<std::string>& a) {
  const char* what = kind == SaveJob::Kind::still ? "still" : kind == SaveJob::Kind::mesh ? "mesh" : "snapshot";
  if (a.size() > 1) return bad(std::string("usage: ") + what + " [FILE] (no spaces)");
  SaveJob job;
  job.kind = kind;
  const std::vector<std::string> exts = kind == SaveJob::Kind::mesh ? mesh_output_extensions() : std::vector<std::string>{".png"};
  if (Status s = resolve_path(a.empty() ? "" : a[0], what, exts, &job.path); !s) return bad(s.message);
  job.view = view_;
  const std::string opts = request_options();
  const std::string scene = options_.render_args.empty() ? "" : " " + options_.render_args;
  if (kind == SaveJob::Kind::snapshot) {
    job.state = state_;
    job.controls = applied_;
    if (options_.quasi_static && live_settled()) {
      job.state_note = "the live pose, solved: the equilibrium under the dialed controls";
      job.equivalent = "(the same pose as: physface render" + scene + (opts.empty() ? "" : " " + opts) + ", up to the path)";
    } else {
      job.state_note = options_.quasi_static ? "the live pose, its solve not finished"
                                             : "the live state at t = " + fixed(state_.t, 2) + ", not settled";
      job.equivalent = "(none: the live state is not an equilibrium)";
    }
  } else {
    job.request = request();
    if (kind == SaveJob::Kind::still)
      job.equivalent = "physface render" + scene + (opts.empty() ? "" : " " + opts) +
                       (view_ == "frontal" ? "" : " --view " + view_) + " -o " + job.path;
    else
      job.equivalent = "physface equilibrium" + scene + (opts.empty() ? "" : " " + opts) + " -o " + job.path;
  }
  jobs_.push_back(std::move(job));
  return ok(std::string("saving ") + what + " " + jobs_.back().path + (kind == SaveJob::Kind::snapshot ? "" : " (settling from rest)"));
}

PanelReply ControlPanel::list() const {
  std::ostringstream s;
  const MuscleRig& rig = world_.rig;
  s << "  #  muscle                              target  applied\n";
  for (Index i = 0; i < rig.n_muscles(); ++i)
    s << std::setw(3) << i + 1 << "  " << std::left << std::setw(34) << rig.names[i] << std::right << std::setw(8)
      << fixed(target_.contraction[i], 3) << std::setw(9) << fixed(applied_.contraction[i], 3) << "\n";
  if (rig.jaw.enabled)
    s << "     jaw (degrees, " << num(rig.jaw.min_deg) << ".." << num(rig.jaw.max_deg) << ")" << std::setw(16)
      << fixed(target_.jaw_deg, 2) << std::setw(9) << fixed(applied_.jaw_deg, 2) << "\n";
  if (!expression_.empty()) s << "  expression " << expression_ << " at emphasis " << num(emphasis_) << "\n";
  const std::string opts = request_options();
  s << "  render options: " << (opts.empty() ? "(none: the neutral face)" : opts);
  return ok(s.str());
}

PanelReply ControlPanel::status() {
  const Residual r = live_residual();
  const EquilibriumOptions& eq = world_.scene.equilibrium;
  const bool settled = options_.quasi_static ? live_settled()
                                             : same_controls(applied_, target_) && r.max_speed <= eq.tol_speed && r.max_force <= eq.tol_force;
  std::ostringstream s;
  if (options_.quasi_static) s << "quasi-static (" << state_.steps << " solver iterations), ";
  else s << "t = " << fixed(state_.t, 2) << " (" << state_.steps << " steps), ";
  s << (diverged_ ? "DIVERGED" : paused_ ? "paused" : "running") << ", residual force " << sci(r.max_force)
    << ", speed " << sci(r.max_speed) << (settled ? " (settled)" : " (settling)") << ", view " << view_;
  if (diverged_) s << "\n" << divergence_ << "\n  type reset to start again from rest";
  return {!diverged_, false, s.str()};
}

// ---------------------------------------------------------------------------------------------
// TerminalMenu

PanelKey panel_key(int code) {
  if (code < 0) return PanelKey::none;
  // the arrows in each backend's codes: GTK keysyms, Qt key codes, Windows virtual keys << 16
  switch (code) {
    case 0xFF51: case 0x01000012: case 0x250000: return PanelKey::orbit_left;
    case 0xFF53: case 0x01000014: case 0x270000: return PanelKey::orbit_right;
    case 0xFF52: case 0x01000013: case 0x260000: return PanelKey::orbit_up;
    case 0xFF54: case 0x01000015: case 0x280000: return PanelKey::orbit_down;
    case 0x01000000: return PanelKey::quit;  // Qt's Escape
    default: break;
  }
  if (code > 0xFF) return PanelKey::none;  // another special key (or one with modifiers)
  switch (code) {
    case 'q': case 27: return PanelKey::quit;
    case ' ': return PanelKey::toggle;
    case 'r': return PanelKey::reset;
    case 'n': case '0': return PanelKey::neutral;
    case 's': return PanelKey::still;
    case 'm': return PanelKey::mesh;
    case 'c': return PanelKey::snapshot;
    case 'f': return PanelKey::frontal;
    case 'o': return PanelKey::oblique;
    case 'h': return PanelKey::help;
    case 'l': return PanelKey::symmetric;
    case 'k': return PanelKey::key;
    case 't': return PanelKey::take;
    case '+': case '=': return PanelKey::emphasis_up;
    case '-': return PanelKey::emphasis_down;
    case 'a': return PanelKey::orbit_left;
    case 'd': return PanelKey::orbit_right;
    case 'w': return PanelKey::orbit_up;
    case 'x': return PanelKey::orbit_down;
    default: break;
  }
  if (code >= '1' && code <= '6') return static_cast<PanelKey>(static_cast<int>(PanelKey::expression_1) + (code - '1'));
  return PanelKey::none;
}

std::string key_command(PanelKey key, const ControlPanel& panel) {
  // emphasis keys step the emphasis slider by 10 percentage points
  const int emphasis = static_cast<int>(std::lround(panel.emphasis() * 100));
  switch (key) {
    case PanelKey::none: case PanelKey::help: return "";
    case PanelKey::quit: return "quit";
    case PanelKey::toggle: return "toggle";
    case PanelKey::reset: return "reset";
    case PanelKey::neutral: return "neutral";
    case PanelKey::still: return "still";
    case PanelKey::mesh: return "mesh";
    case PanelKey::snapshot: return "snapshot";
    case PanelKey::frontal: return "view frontal";
    case PanelKey::oblique: return "view oblique";
    case PanelKey::symmetric: return panel.symmetric() ? "symmetric off" : "symmetric on";
    case PanelKey::key: return "key";
    case PanelKey::take: return "take";
    case PanelKey::emphasis_up: return "emphasis " + std::to_string(std::min(200, emphasis + 10)) + "%";
    case PanelKey::emphasis_down: return "emphasis " + std::to_string(std::max(0, emphasis - 10)) + "%";
    // orbit: a/d or left/right arrows turn, w/x or up/down arrows tilt (5 degrees)
    case PanelKey::orbit_left: return "orbit 5 0";
    case PanelKey::orbit_right: return "orbit -5 0";
    case PanelKey::orbit_up: return "orbit 0 5";
    case PanelKey::orbit_down: return "orbit 0 -5";
    default: break;
  }
  static const char* const names[] = {"happiness", "sadness", "surprise", "anger", "fear", "disgust"};
  const int e = static_cast<int>(key) - static_cast<int>(PanelKey::expression_1);
  return e >= 0 && e < 6 ? std::string("expression ") + names[e] : "";
}

TerminalMenu::TerminalMenu(ControlPanel& panel, Saver& saver, bool interactive)
    : panel_(panel), saver_(saver), interactive_(interactive) {}

std::string TerminalMenu::banner() const {
  const World& w = panel_.world();
  std::ostringstream s;
  s << "physface panel: scene '" << w.scene.name << "', " << w.model.n_nodes << " nodes, " << w.rig.n_muscles()
    << " muscles" << (w.rig.jaw.enabled ? ", jaw " + num(w.rig.jaw.min_deg) + ".." + num(w.rig.jaw.max_deg) + " deg" : "")
    << "; saves go to " << panel_.folder();
  return s.str();
}

std::string TerminalMenu::menu() const {
  return "  1 set a muscle           5 save a still (.png)\n"
         "  2 set the jaw            6 save a mesh (.obj)\n"
         "  3 apply an expression    7 neutral face\n"
         "  4 list contractions      8 simulate frames, status\n"
         "  9 help: every command    0 quit\n"
         "  (or type a command, e.g. muscle zygomatic_major_left 0.5)";
}

std::string TerminalMenu::prompt() const {
  if (!interactive_) return "";
  const World& w = panel_.world();
  const std::size_t stage = answers_.size();
  switch (choice_) {
    case 1: {
      if (stage == 0)
        return "muscle: a name, or its number 1.." + std::to_string(w.rig.n_muscles()) + " (choice 4 lists them)> ";
      // the muscle by name, also when it was given by number
      std::string name = answers_[0];
      if (!name.empty() && name.size() < 4 && std::all_of(name.begin(), name.end(), [](char c) { return c >= '0' && c <= '9'; })) {
        const int number = std::stoi(name);
        if (number >= 1 && number <= w.rig.n_muscles()) name = w.rig.names[static_cast<std::size_t>(number - 1)];
      }
      return "contraction of " + name + " (0..1 or 0%..100%)> ";
    }
    case 2:
      return "jaw degrees (" + num(w.rig.jaw.min_deg) + ".." + num(w.rig.jaw.max_deg) + ")> ";
    case 3:
      return stage == 0 ? "expression (" + w.facs.expression_list() + ")> "
                        : "emphasis 0..2 [" + num(panel_.emphasis()) + "]> ";
    case 5: return "still file, .png, in " + panel_.folder() + " [automatic name]> ";
    case 6: return "mesh file, .obj .ply .stl, in " + panel_.folder() + " [automatic name]> ";
    case 8: return "frames to simulate (" + std::to_string(panel_.steps_per_frame()) + " steps each) [25]> ";
    default: return "panel> ";
  }
}

std::string TerminalMenu::status_line() {
  const World& w = panel_.world();
  std::ostringstream s;
  const Controls& t = panel_.target();
  int contracted = 0;
  for (Real c : t.contraction) contracted += c > 0;
  if (panel_.diverged()) {
    s << "DIVERGED (type reset)";
  } else {
    if (panel_.quasi_static()) s << "quasi-static, ";
    else s << "t = " << fixed(panel_.state().t, 2) << " s, ";
    const Residual r = panel_.live_residual();
    s << (panel_.live_settled() ? "at the pose" : "on its way to the pose") << " (residual " << sci(r.max_force) << ")";
  }
  s << "; " << contracted << (contracted == 1 ? " muscle" : " muscles") << " contracted";
  if (w.rig.jaw.enabled) s << ", jaw " << fixed(t.jaw_deg, 1) << " deg";
  if (!panel_.active_expression().empty()) s << ", " << panel_.active_expression() << " x" << num(panel_.emphasis());
  return s.str();
}

std::string TerminalMenu::overview() const {
  const World& w = panel_.world();
  const Controls& t = panel_.target();
  std::ostringstream s;
  constexpr int kWidth = 20;
  auto bar = [&](const std::string& name, Real fraction, const std::string& value) {
    const int filled = static_cast<int>(std::lround(std::clamp<Real>(fraction, 0, 1) * kWidth));
    s << "  " << std::left << std::setw(34) << name << std::right << std::string(static_cast<std::size_t>(filled), '#')
      << std::string(static_cast<std::size_t>(kWidth - filled), '.') << " " << value << "\n";
  };
  for (Index i = 0; i < w.rig.n_muscles(); ++i) {
    const Real c = t.contraction[static_cast<std::size_t>(i)];
    if (c > 0) bar(w.rig.names[static_cast<std::size_t>(i)], c, fixed(c, 2));
  }
  if (w.rig.jaw.enabled && t.jaw_deg != 0)
    bar("jaw (degrees)", (t.jaw_deg - w.rig.jaw.min_deg) / std::max<Real>(w.rig.jaw.max_deg - w.rig.jaw.min_deg, 1e-9),
        fixed(t.jaw_deg, 1));
  std::string text = s.str();
  if (text.empty()) return "  (no muscle contracted: the neutral face)";
  text.pop_back();
  return text;
}

void TerminalMenu::catch_up() {
  // to the pose the controls say, within the budget: the menu has no frames to show on the way
  for (int done = 0; done < kCatchUpSteps && !panel_.paused() && !panel_.diverged() && !panel_.live_settled();) {
    const int n = panel_.advance(panel_.quasi_static() ? 200 : 100);
    if (n <= 0) break;
    done += n;
  }
}

PanelReply TerminalMenu::run(const std::string& command) {
  PanelReply r = panel_.execute(command);
  const std::vector<std::string> words = split_words(command);
  const std::string first = words.empty() ? "" : lower(words[0]);
  // interactive: the pose before the next prompt and before a snapshot of it
  if (interactive_ && r.ok && !r.quit && first != "frames" && first != "status") catch_up();
  for (const SaveJob& job : panel_.take_jobs()) {
    const PanelReply s = saver_.run(job);
    r.ok = r.ok && s.ok;
    r.text += (r.text.empty() ? "" : "\n") + s.text;
  }
  if (!r.ok) ++failures_;
  if (!interactive_ && !trim(command).empty() && trim(command)[0] != '#')
    r.text = "> " + printable(trim(command), 200) + (r.text.empty() ? "" : "\n" + r.text);
  if (interactive_ && !r.quit && !trim(command).empty()) {
    if (first == "list") r.text += "\n" + overview();
    r.text += (r.text.empty() ? "" : "\n") + std::string("[") + status_line() + "]";
  }
  return r;
}

PanelReply TerminalMenu::back_to_menu(PanelReply r) {
  choice_ = 0;
  answers_.clear();
  if (interactive_ && !r.ok) r.text += "\n" + menu();
  return r;
}

PanelReply TerminalMenu::feed(const std::string& raw) {
  const std::string line = trim(raw);
  if (choice_ == 0) {
    if (line.empty()) return ok(interactive_ ? menu() : "");
    if (line.size() == 1 && line[0] >= '0' && line[0] <= '9') {
      switch (line[0]) {
        case '4': return run("list");
        case '7': return run("neutral");
        case '9': return ok(panel_.help_text() + (interactive_ ? "\n" + menu() : ""));
        case '0': return run("quit");
        default:
          choice_ = line[0] - '0';
          answers_.clear();
          return ok("");
      }
    }
    return back_to_menu(run(line));
  }
  // an answer to a prompt of a numbered choice
  const int choice = choice_;
  const bool required = (choice == 1) || (choice == 2) || (choice == 3 && answers_.empty());
  if (line.empty() && required) return back_to_menu(ok("cancelled"));
  if (split_words(line).size() > 1) {
    ++failures_;
    return back_to_menu(bad("'" + printable(line) + "': one value, please; back to the menu"));
  }
  answers_.push_back(line);
  switch (choice) {
    case 1:
      if (answers_.size() == 1) {
        // check the name now, so a typo does not wait for a value
        if (!panel_.knows_muscle(line)) {
          ++failures_;
          return back_to_menu(bad("unknown muscle '" + printable(line, 40) + "'; see 4 for the list; back to the menu"));
        }
        return ok("");
      }
      return back_to_menu(run("muscle " + answers_[0] + " " + answers_[1]));
    case 2: return back_to_menu(run("jaw " + answers_[0]));
    case 3:
      if (answers_.size() == 1) {
        if (!panel_.world().facs.find_expression(lower(answers_[0]))) {
          ++failures_;
          return back_to_menu(bad("unknown expression '" + printable(answers_[0], 40) + "'; give one of: " +
                                  panel_.world().facs.expression_list()));
        }
        return ok("");
      }
      return back_to_menu(run("expression " + answers_[0] + (answers_[1].empty() ? "" : " " + answers_[1])));
    case 5: return back_to_menu(run("still " + answers_[0]));
    case 6: return back_to_menu(run("mesh " + answers_[0]));
    case 8: return back_to_menu(run("frames " + (answers_[0].empty() ? std::string("25") : answers_[0])));
    default: return back_to_menu(ok(""));
  }
}

}  // namespace physface
