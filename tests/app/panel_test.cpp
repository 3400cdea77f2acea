// The control panel: the state machine in-process (commands, ranges, the live simulation, the
// watchdog, the numbered menu, save jobs), then the program as a user runs it: a scripted
// terminal session whose still and mesh equal `physface render` / `physface equilibrium`,
// garbage on the terminal, and the desktop window under Xvfb.
#include <gtest/gtest.h>

#include "support/cli.h"

#include <array>
#include <cstdio>
#include <cstdlib>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

// The state machine is compiled into the executable, not into a library the tests link;
// compile it here. If the build gains a panel library, define PHYSFACE_PANEL_LINKED for the tests.
#ifndef PHYSFACE_PANEL_LINKED
#include "app/panel.cpp"
#else
#include "app/panel.h"
#endif
#include "physface/io/image_io.h"
#include "physface/io/mesh_io.h"
#include "physface/io/timeline_io.h"

namespace {

namespace fs = std::filesystem;
using namespace physface;

// ---------------------------------------------------------------------------------------------
// helpers

using physface::test::CliRun;
using physface::test::run_shell;

CliRun run(const std::string& args) { return run_shell(std::string(PHYSFACE_BINARY) + " " + args); }

// a fresh directory per test, so tests may run in parallel
std::string test_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = fs::temp_directory_path() / "physface_panel_test" / (std::string(info->test_suite_name()) + "." + info->name());
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

void write_file(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

const World& face_world() {
  static World* w = [] {
    auto* world = new World;
    const Status s = load_world("face", {}, world);
    if (!s) ADD_FAILURE() << s.message;
    return world;
  }();
  return *w;
}

// a drawer that records what it was asked to draw (no GL needed)
struct RecordingDraw {
  std::vector<SimState> states;
  std::vector<std::string> views;
  DrawFn fn() {
    return [this](const SimState& s, const Controls&, const std::string& view, Image* out) {
      states.push_back(s);
      views.push_back(view);
      out->width = out->height = 16;
      out->rgb.assign(16 * 16 * 3, 128);
      return Status::success();
    };
  }
};

Index muscle(const World& w, const std::string& name) { return w.rig.find(name); }

// ---------------------------------------------------------------------------------------------
// the state machine

TEST(PanelCommands, SetMusclesAndJawWithinTheirRanges) {
  const World& w = face_world();
  ControlPanel p(w);
  const Index zl = muscle(w, "zygomatic_major_left");
  ASSERT_GE(zl, 0);
  EXPECT_TRUE(p.execute("muscle zygomatic_major_left 0.5").ok);
  EXPECT_EQ(p.target().contraction[zl], 0.5);
  // a number from `list` and the NAME=VALUE form
  EXPECT_TRUE(p.execute("muscle " + std::to_string(zl + 1) + " 0.25").ok);
  EXPECT_EQ(p.target().contraction[zl], 0.25);
  EXPECT_TRUE(p.execute("zygomatic_major_left=0.75").ok);
  EXPECT_EQ(p.target().contraction[zl], 0.75);
  EXPECT_TRUE(p.execute("jaw 12.5").ok);
  EXPECT_EQ(p.target().jaw_deg, 12.5);

  // out of range, not a number, unknown: rejected with what is allowed, nothing changes
  const Controls before = p.target();
  PanelReply r = p.execute("muscle zygomatic_major_left 1.5");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.text.find("0..1"), std::string::npos) << r.text;
  r = p.execute("muscle zygomatic_major_left -0.1");
  EXPECT_FALSE(r.ok);
  r = p.execute("muscle zygomatic_major_left nan");
  EXPECT_FALSE(r.ok);
  r = p.execute("muscle zygomatic_major_left 1e400");
  EXPECT_FALSE(r.ok);
  r = p.execute("muscle no_such_muscle 0.5");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.text.find("orbicularis_oris"), std::string::npos) << "lists the valid names: " << r.text;
  r = p.execute("muscle 0 0.5");
  EXPECT_FALSE(r.ok);
  r = p.execute("jaw 40");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.text.find("0..25"), std::string::npos) << r.text;
  r = p.execute("jaw");
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(p.target().contraction, before.contraction);
  EXPECT_EQ(p.target().jaw_deg, before.jaw_deg);
}

TEST(PanelCommands, PercentReadsAsTheSameDoubleAsTheDecimal) {
  // a slider at 30 % must reproduce `--muscle NAME=0.3` bit for bit
  const World& w = face_world();
  ControlPanel p(w);
  const Index zl = muscle(w, "zygomatic_major_left");
  for (int k = 0; k <= 100; ++k) {
    ASSERT_TRUE(p.execute("muscle zygomatic_major_left " + std::to_string(k) + "%").ok);
    ControlRequest::Muscle m;
    std::ostringstream text;
    text << "zygomatic_major_left=" << (k == 100 ? "1" : k < 10 ? "0.0" + std::to_string(k) : "0." + std::to_string(k));
    ASSERT_TRUE(parse_muscle_arg(text.str(), &m).ok);
    EXPECT_EQ(p.target().contraction[zl], m.value) << k;
  }
}

TEST(PanelCommands, ExpressionsResolveLikeTheCommandLine) {
  const World& w = face_world();
  ControlPanel p(w);
  ASSERT_TRUE(p.execute("expression happiness 0.7").ok);
  ControlRequest req;
  req.expressions.push_back({"happiness", 0.7});
  Controls expect;
  ASSERT_TRUE(resolve_controls(w.rig, w.facs, req, &expect).ok);
  EXPECT_EQ(p.target().contraction, expect.contraction);
  EXPECT_EQ(p.target().jaw_deg, expect.jaw_deg);
  EXPECT_EQ(p.active_expression(), "happiness");
  EXPECT_EQ(p.request_options(), "--expression happiness:0.7");
  // the emphasis slider re-applies the active expression
  ASSERT_TRUE(p.execute("emphasis 50%").ok);
  req.expressions[0].emphasis = 0.5;
  ASSERT_TRUE(resolve_controls(w.rig, w.facs, req, &expect).ok);
  EXPECT_EQ(p.target().contraction, expect.contraction);
  // a manual change leaves the expression: the request lists every muscle, and resolves back
  ASSERT_TRUE(p.execute("muscle mentalis_left 0.2").ok);
  EXPECT_TRUE(p.active_expression().empty());
  Controls again;
  ASSERT_TRUE(resolve_controls(w.rig, w.facs, p.request(), &again).ok);
  EXPECT_EQ(again.contraction, p.target().contraction);
  EXPECT_EQ(again.jaw_deg, p.target().jaw_deg);
  // wrong input
  EXPECT_FALSE(p.execute("expression glee").ok);
  EXPECT_FALSE(p.execute("expression happiness 3").ok);
  EXPECT_FALSE(p.execute("emphasis -1").ok);
  ASSERT_TRUE(p.execute("neutral").ok);
  for (Real c : p.target().contraction) EXPECT_EQ(c, 0);
  EXPECT_EQ(p.target().jaw_deg, 0);
}

TEST(PanelCommands, AnActionUnitLayersOnTheCurrentControls) {
  const World& w = face_world();
  ControlPanel p(w);
  ASSERT_TRUE(p.execute("expression happiness").ok);
  const Controls smile = p.target();
  const PanelReply r = p.execute("au 43");
  ASSERT_TRUE(r.ok) << r.text;
  EXPECT_NE(r.text.find("Eyes closed"), std::string::npos) << r.text;
  EXPECT_TRUE(p.active_expression().empty());
  // AU 43's muscles take its values; the smile's stay
  const Index closer = w.rig.find("orbicularis_oculi_upper_lid_left"), zyg = w.rig.find("zygomatic_major_left");
  EXPECT_DOUBLE_EQ(p.target().contraction[closer], 1.0);
  EXPECT_DOUBLE_EQ(p.target().contraction[zyg], smile.contraction[zyg]);
  EXPECT_GT(smile.contraction[zyg], 0.0);
  EXPECT_EQ(p.target().jaw_deg, smile.jaw_deg);
  // again at half intensity: set, not added
  ASSERT_TRUE(p.execute("au 43 0.5").ok);
  EXPECT_DOUBLE_EQ(p.target().contraction[closer], 0.5);
  // a jaw AU sets the jaw
  ASSERT_TRUE(p.execute("au 26").ok);
  EXPECT_DOUBLE_EQ(p.target().jaw_deg, 12.0);
  // the request it lists resolves back to the same controls
  Controls again;
  ASSERT_TRUE(resolve_controls(w.rig, w.facs, p.request(), &again).ok);
  EXPECT_EQ(again.contraction, p.target().contraction);
  // wrong input: one line each, nothing changed
  const Controls before = p.target();
  for (const char* bad : {"au", "au 99", "au 28", "au 12 3", "au x", "au 12.5", "au 12 1 2"}) {
    const PanelReply b = p.execute(bad);
    EXPECT_FALSE(b.ok) << bad;
    EXPECT_EQ(b.text.find('\n'), std::string::npos) << b.text;
  }
  EXPECT_EQ(p.target().contraction, before.contraction);
}

TEST(PanelCommands, SymmetricLinksTheSides) {
  const World& w = face_world();
  ControlPanel p(w);
  ASSERT_TRUE(p.execute("symmetric on").ok);
  ASSERT_TRUE(p.execute("muscle risorius_left 0.4").ok);
  EXPECT_EQ(p.target().contraction[muscle(w, "risorius_right")], 0.4);
  ASSERT_TRUE(p.execute("symmetric off").ok);
  ASSERT_TRUE(p.execute("muscle risorius_left 0.1").ok);
  EXPECT_EQ(p.target().contraction[muscle(w, "risorius_right")], 0.4);
  EXPECT_FALSE(p.execute("symmetric maybe").ok);
}

TEST(PanelCommands, UnknownAndGarbageInputIsRejectedWithTheCommandList) {
  const World& w = face_world();
  ControlPanel p(w);
  PanelReply r = p.execute("frobnicate 3");
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(r.quit);
  EXPECT_NE(r.text.find("muscle, jaw, expression"), std::string::npos) << r.text;
  // control bytes and invalid UTF-8 come back as '?', never raw
  std::string garbage = "\x01\x02\xff\xfe mus";
  garbage += '\0';
  garbage += "cle";
  r = p.execute(garbage);
  EXPECT_FALSE(r.ok);
  for (unsigned char c : r.text) EXPECT_TRUE(c == '\n' || (c >= 0x20 && c < 0x7f)) << int(c);
  // a very long line is answered with a short message
  r = p.execute(std::string(100000, 'x'));
  EXPECT_FALSE(r.ok);
  EXPECT_LT(r.text.size(), 400u);
  r = p.execute("muscle " + std::string(100000, 'a') + " 0.5");
  EXPECT_FALSE(r.ok);
  EXPECT_LT(r.text.size(), 2000u);
  EXPECT_FALSE(p.execute("frames 0").ok);
  EXPECT_FALSE(p.execute("frames 99999999999999999999").ok);
  EXPECT_FALSE(p.execute("view sideways").ok);
  EXPECT_FALSE(p.execute("orbit 1").ok);
  EXPECT_FALSE(p.execute("still a.jpg").ok);
  EXPECT_FALSE(p.execute("mesh /nonexistent_dir/a.obj").ok);
  EXPECT_TRUE(p.execute("").ok);
  EXPECT_TRUE(p.execute("   # a comment").ok);
  EXPECT_TRUE(p.execute("quit").quit);
  EXPECT_TRUE(p.take_jobs().empty());
}

TEST(PanelCommands, ViewsAndOrbit) {
  const World& w = face_world();
  ControlPanel p(w);
  EXPECT_EQ(p.view(), "frontal");
  ASSERT_TRUE(p.execute("orbit 20 5").ok);
  EXPECT_EQ(p.view(), "20,5");
  ASSERT_TRUE(p.execute("orbit 0 200").ok == false);
  ASSERT_TRUE(p.execute("orbit 0 100").ok);
  EXPECT_EQ(p.view(), "20,80");  // elevation stops short of the pole
  ASSERT_TRUE(p.execute("view oblique").ok);
  EXPECT_EQ(p.view(), "oblique");
  ASSERT_TRUE(p.execute("view -15,10").ok);
  EXPECT_EQ(p.view(), "-15,10");
}

TEST(PanelSimulation, ControlsRampInAndTheTissueFollows) {
  const World& w = face_world();
  ControlPanel p(w);
  const Index zl = muscle(w, "zygomatic_major_left");
  const Real dt = w.scene.sim.dt, ramp = w.scene.equilibrium.ramp_time;
  ASSERT_TRUE(p.execute("muscle zygomatic_major_left 1").ok);
  EXPECT_EQ(p.applied().contraction[zl], 0.0);  // nothing moves until the simulation runs
  EXPECT_EQ(p.advance(), 5);                    // one displayed frame: the paper's 5 steps
  EXPECT_NEAR(p.applied().contraction[zl], 5 * dt / ramp, 1e-12);
  EXPECT_EQ(p.state().steps, 5);
  // the full contraction arrives after the ramp time, and the skin keeps moving toward equilibrium
  for (int f = 0; f < 20; ++f) p.advance();
  EXPECT_EQ(p.applied().contraction[zl], 1.0);
  const Matrix3X moved = surface_positions(w.model, p.state());
  const Matrix3X rest_surface = w.model.node_rest.leftCols(w.model.n_surface);
  EXPECT_GT((moved - rest_surface).colwise().norm().maxCoeff(), 0.05) << "the smile pulls the mouth corner";
  // pause stops time; frames while paused simulate nothing
  ASSERT_TRUE(p.execute("pause").ok);
  const Real t = p.state().t;
  EXPECT_EQ(p.advance(), 0);
  EXPECT_EQ(p.state().t, t);
  ASSERT_TRUE(p.execute("resume").ok);
  PanelReply r = p.execute("frames 10");
  EXPECT_TRUE(r.ok) << r.text;
  EXPECT_EQ(p.state().steps, 5 * 31);
  EXPECT_NE(p.execute("status").text.find("running"), std::string::npos);
  // reset: rest state and neutral controls
  ASSERT_TRUE(p.execute("reset").ok);
  EXPECT_EQ(p.state().steps, 0);
  EXPECT_EQ(p.target().contraction[zl], 0.0);
  EXPECT_EQ((surface_positions(w.model, p.state()) - rest_surface).norm(), 0.0);
}

TEST(PanelSimulation, LiveRunSettlesNearTheSettledEquilibrium) {
  // the live view (ramped, continuous) and a saved still (settled from rest) reach the same face
  const World& w = face_world();
  ControlPanel p(w);
  ASSERT_TRUE(p.execute("muscle zygomatic_major_left 0.6").ok);
  ASSERT_TRUE(p.execute("jaw 6").ok);
  int frames = 0;
  while (!p.live_settled() && frames < 4000) {
    p.advance();
    ++frames;
  }
  ASSERT_TRUE(p.live_settled()) << "not settled after " << frames << " frames";
  // the dynamic still: the same relaxation from rest, within the equilibrium tolerance of one equilibrium
  World dynamic;
  ASSERT_TRUE(load_world("face", {"equilibrium.solver=\"dynamic\""}, &dynamic).ok);
  SettleResult r;
  ASSERT_TRUE(settle(dynamic, p.request(), &r).ok);
  ASSERT_TRUE(r.summary.usable());
  const Real d = (surface_positions(w.model, p.state()) - surface_positions(w.model, r.state)).colwise().norm().maxCoeff();
  EXPECT_LT(d, 0.02) << "cm";
  // the default still, the static solve, finds the lowest-energy equilibrium near it (docs/model.md,
  // "Equilibria and the path"): measured 0.068 cm from the live view here
  SettleResult s;
  ASSERT_TRUE(settle(w, p.request(), &s).ok);
  ASSERT_TRUE(s.summary.usable());
  const Real ds = (surface_positions(w.model, p.state()) - surface_positions(w.model, s.state)).colwise().norm().maxCoeff();
  EXPECT_LT(ds, 0.1) << "cm";
}

TEST(PanelSimulation, WatchdogStopsTheRunAndResetRecovers) {
  World w;
  // far beyond the stable step, and stills by the same dynamics (a static solve takes no time step)
  ASSERT_TRUE(load_world("face", {"sim.dt=0.4", "equilibrium.solver=\"dynamic\""}, &w).ok);
  ControlPanel p(w);
  ASSERT_TRUE(p.execute("expression surprise").ok);
  PanelReply r = p.execute("frames 50");
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(p.diverged());
  EXPECT_NE(p.divergence().find("diverged"), std::string::npos) << p.divergence();
  EXPECT_NE(r.text.find("reset"), std::string::npos) << "offers reset: " << r.text;
  EXPECT_EQ(p.advance(), 0) << "a diverged run does not step on";
  // a still of these controls settles from rest and fails cleanly, writing nothing
  const std::string dir = test_dir();
  ASSERT_TRUE(p.execute("folder " + dir).ok);
  ASSERT_TRUE(p.execute("still").ok);
  RecordingDraw draw;
  Saver saver(w, draw.fn());
  for (const SaveJob& job : p.take_jobs()) {
    const PanelReply s = saver.run(job);
    EXPECT_FALSE(s.ok);
    EXPECT_FALSE(fs::exists(job.path));
  }
  EXPECT_TRUE(draw.states.empty());
  ASSERT_TRUE(p.execute("reset").ok);
  EXPECT_FALSE(p.diverged());
  EXPECT_EQ(p.state().t, 0);
}

TEST(PanelSaves, StillsAndMeshesSettleFromRestLikeRenderAndEquilibrium) {
  const World& w = face_world();
  const std::string dir = test_dir();
  ControlPanel p(w);
  ASSERT_TRUE(p.execute("folder " + dir).ok);
  ASSERT_TRUE(p.execute("muscle angular_depressor_left 0.4").ok);
  ASSERT_TRUE(p.execute("jaw 8").ok);
  for (int f = 0; f < 7; ++f) p.advance();  // the live state is mid-way: saves must not use it
  ASSERT_TRUE(p.execute("view oblique").ok);
  ASSERT_TRUE(p.execute("still").ok);
  ASSERT_TRUE(p.execute("mesh face.obj").ok);
  ASSERT_TRUE(p.execute("snapshot").ok);
  std::vector<SaveJob> jobs = p.take_jobs();
  ASSERT_EQ(jobs.size(), 3u);
  EXPECT_EQ(fs::path(jobs[0].path).filename(), "still_001.png");
  EXPECT_EQ(fs::path(jobs[1].path).filename(), "face.obj");
  EXPECT_EQ(fs::path(jobs[2].path).filename(), "snapshot_001.png");
  EXPECT_NE(jobs[0].equivalent.find("physface render --muscle angular_depressor_left=0.4 --jaw 8 --view oblique -o "),
            std::string::npos) << jobs[0].equivalent;
  EXPECT_NE(jobs[1].equivalent.find("physface equilibrium --muscle angular_depressor_left=0.4 --jaw 8 -o "),
            std::string::npos) << jobs[1].equivalent;
  RecordingDraw draw;
  Saver saver(w, draw.fn());
  for (const SaveJob& job : jobs) {
    const PanelReply r = saver.run(job);
    EXPECT_TRUE(r.ok) << r.text;
    EXPECT_TRUE(fs::exists(job.path)) << job.path;
  }
  // what render would settle
  ControlRequest req;
  req.muscles.push_back({"angular_depressor_left", 0.4});
  req.jaw_deg = 8.0;
  SettleResult ref;
  ASSERT_TRUE(settle(w, req, &ref).ok);
  ASSERT_EQ(draw.states.size(), 2u);
  EXPECT_EQ(draw.views[0], "oblique");
  EXPECT_EQ(draw.states[0].x, ref.state.x) << "the still draws the settled equilibrium, bit for bit";
  EXPECT_EQ(draw.states[1].x, p.state().x) << "the snapshot draws the live state";
  // the mesh equals equilibrium's output byte for byte
  const std::string ref_mesh = dir + "/ref.obj";
  ASSERT_TRUE(write_mesh(ref_mesh, surface_positions(w.model, ref.state), w.model.surface.triangles).ok);
  EXPECT_EQ(read_file(jobs[1].path), read_file(ref_mesh));
}

TEST(PanelMenu, NumberedChoicesPromptAndWrongInputReturnsToTheMenu) {
  const World& w = face_world();
  const std::string dir = test_dir();
  ControlPanel p(w);
  ASSERT_TRUE(p.execute("folder " + dir).ok);
  RecordingDraw draw;
  Saver saver(w, draw.fn());
  TerminalMenu m(p, saver, true);
  EXPECT_NE(m.banner().find("41 muscles"), std::string::npos) << m.banner();
  EXPECT_NE(m.menu().find("1 set a muscle"), std::string::npos);
  EXPECT_EQ(m.prompt(), "panel> ");
  // 1: muscle, then its contraction
  EXPECT_TRUE(m.feed("1").ok);
  EXPECT_NE(m.prompt().find("muscle"), std::string::npos);
  EXPECT_TRUE(m.feed("risorius_left").ok);
  EXPECT_NE(m.prompt().find("contraction of risorius_left"), std::string::npos) << m.prompt();
  EXPECT_TRUE(m.feed("45%").ok);
  EXPECT_EQ(p.target().contraction[muscle(w, "risorius_left")], 0.45);
  EXPECT_EQ(m.prompt(), "panel> ");
  // an unknown muscle: what is allowed, then the menu again
  PanelReply r = m.feed("1");
  r = m.feed("cheek");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.text.find("1 set a muscle"), std::string::npos) << "shows the menu: " << r.text;
  EXPECT_EQ(m.prompt(), "panel> ");
  // a value out of range
  m.feed("2");
  r = m.feed("90");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.text.find("0..25"), std::string::npos) << r.text;
  // 3: an expression with the default emphasis
  m.feed("3");
  m.feed("surprise");
  EXPECT_TRUE(m.feed("").ok);
  EXPECT_EQ(p.active_expression(), "surprise");
  // 4 lists, 9 helps, an empty answer to a required prompt cancels
  EXPECT_NE(m.feed("4").text.find("orbicularis_oris"), std::string::npos);
  EXPECT_NE(m.feed("9").text.find("still [FILE.png]"), std::string::npos);
  m.feed("1");
  EXPECT_EQ(m.feed("").text, "cancelled");
  // 6: a mesh with an automatic name, saved at once
  m.feed("6");
  r = m.feed("");
  EXPECT_TRUE(r.ok) << r.text;
  EXPECT_TRUE(fs::exists(dir + "/mesh_001.obj")) << r.text;
  // commands typed directly work as well; 0 quits
  EXPECT_TRUE(m.feed("jaw 3").ok);
  EXPECT_TRUE(m.feed("0").quit);
  EXPECT_EQ(m.failures(), 2);
}

TEST(PanelMenu, TheMenuCatchesUpWithEachCommandAndShowsWhereItIs) {
  const World& w = face_world();
  const std::string dir = test_dir();
  PanelOptions po;
  po.quasi_static = true;  // the command's default
  ControlPanel p(w, po);
  ASSERT_TRUE(p.execute("folder " + dir).ok);
  RecordingDraw draw;
  Saver saver(w, draw.fn());
  TerminalMenu m(p, saver, true);
  // a command, and the pose it asks for is reached before the next prompt, with a status line
  PanelReply r = m.feed("expression happiness");
  ASSERT_TRUE(r.ok) << r.text;
  EXPECT_TRUE(p.live_settled());
  EXPECT_NE(r.text.find("[quasi-static, at the pose"), std::string::npos) << r.text;
  EXPECT_NE(r.text.find("happiness x1]"), std::string::npos) << r.text;
  // the prompt names a muscle given by its number
  m.feed("1");
  m.feed("5");
  EXPECT_EQ(m.prompt(), "contraction of " + w.rig.names[4] + " (0..1 or 0%..100%)> ");
  r = m.feed("0.6");
  EXPECT_TRUE(r.ok) << r.text;
  EXPECT_TRUE(p.live_settled());
  // the overview: one bar per contracted muscle
  r = m.feed("4");
  EXPECT_NE(r.text.find(w.rig.names[4]), std::string::npos) << r.text;
  EXPECT_NE(r.text.find("############........ 0.60"), std::string::npos) << r.text;
  // a snapshot is the pose the controls say: the caught-up live state, an equilibrium of them (warm
  // from the last pose it may be a neighbour of the still's, settled from rest: docs/animation.md)
  ASSERT_TRUE(m.feed("snapshot").ok);
  ASSERT_EQ(draw.states.size(), 1u);
  EXPECT_EQ(surface_positions(w.model, draw.states[0]), surface_positions(w.model, p.state()));
  EXPECT_LT(p.live_residual().max_force, 1e-3);
  SettleResult still;
  ASSERT_TRUE(settle(w, p.request(), &still).ok);
  const Real d = (surface_positions(w.model, draw.states[0]) - surface_positions(w.model, still.state)).colwise().norm().maxCoeff();
  std::printf("snapshot after the menu's catch-up: %.4f cm from the still\n", d);
  EXPECT_LT(d, 0.3) << "cm between the snapshot and the still";
  // a script (not interactive) advances only on frames, as it says
  ControlPanel q(w, po);
  TerminalMenu script(q, saver, false);
  r = script.feed("expression surprise");
  EXPECT_FALSE(q.live_settled());
  EXPECT_EQ(r.text.find("[quasi-static"), std::string::npos) << r.text;
}

TEST(PanelKeys, ArrowsOrbitInTheQtGtkAndWindowsCodes) {
  // Debian's HighGUI is the Qt backend: its arrows are Qt::Key_Left.. (0x01000012..), which the
  // window once ignored, matching only GTK's keysyms
  EXPECT_EQ(panel_key(0x01000012), PanelKey::orbit_left);
  EXPECT_EQ(panel_key(0x01000013), PanelKey::orbit_up);
  EXPECT_EQ(panel_key(0x01000014), PanelKey::orbit_right);
  EXPECT_EQ(panel_key(0x01000015), PanelKey::orbit_down);
  EXPECT_EQ(panel_key(0xFF51), PanelKey::orbit_left);
  EXPECT_EQ(panel_key(0xFF54), PanelKey::orbit_down);
  EXPECT_EQ(panel_key(0x250000), PanelKey::orbit_left);
  EXPECT_EQ(panel_key(0x01000000), PanelKey::quit);  // Qt's Escape
  EXPECT_EQ(panel_key(27), PanelKey::quit);
  EXPECT_EQ(panel_key('a'), PanelKey::orbit_left);
  EXPECT_EQ(panel_key('3'), PanelKey::expression_3);
  EXPECT_EQ(panel_key('s'), PanelKey::still);
  EXPECT_EQ(panel_key(-1), PanelKey::none);
  EXPECT_EQ(panel_key('z'), PanelKey::none);
  // a code whose low 16 bits look like a letter is not that letter (0x01000061 is no 'a')
  EXPECT_EQ(panel_key(0x01000061), PanelKey::none);
  EXPECT_EQ(panel_key(0x01000071), PanelKey::none);
}

TEST(PanelTake, KeysSaveAsAScriptThatAnimatePlaysBackExactly) {
  const World& w = face_world();
  const std::string dir = test_dir();
  ControlPanel p(w);
  ASSERT_TRUE(p.execute("folder " + dir).ok);
  EXPECT_FALSE(p.execute("take").ok);  // nothing keyed yet
  // three keys: a smile at 0, an asymmetric accent at 0.5 s, surprise with the jaw at 1.25 s
  ASSERT_TRUE(p.execute("expression happiness 0.8").ok);
  ASSERT_TRUE(p.execute("key").ok);
  const Controls k0 = p.target();
  ASSERT_TRUE(p.execute("muscle zygomatic_major_left 0.9").ok);
  ASSERT_TRUE(p.execute("key 0.5").ok);
  ASSERT_TRUE(p.execute("expression surprise").ok);
  ASSERT_TRUE(p.execute("jaw 7.25").ok);
  ASSERT_TRUE(p.execute("key 1.25").ok);
  const Controls k2 = p.target();
  // keying at a time that has a key replaces it; unkey removes one; keys lists them
  ASSERT_TRUE(p.execute("key 0.5").ok);
  EXPECT_EQ(p.keys().size(), 3u);
  EXPECT_TRUE(p.execute("key 1.0").ok);
  EXPECT_TRUE(p.execute("unkey 1.0").ok);
  EXPECT_FALSE(p.execute("unkey 7").ok);
  EXPECT_FALSE(p.execute("key -1").ok);
  EXPECT_NE(p.execute("keys").text.find("1.25 s  jaw 7.2"), std::string::npos) << p.execute("keys").text;
  const PanelReply saved = p.execute("take t.toml");
  ASSERT_TRUE(saved.ok) << saved.text;
  EXPECT_NE(saved.text.find("3 keys over 1.25 s"), std::string::npos) << saved.text;
  // the script resolves to exactly each key's controls at its time, and linearly between them
  Timeline tl;
  ASSERT_TRUE(load_timeline(dir + "/t.toml", &tl).ok);
  EXPECT_EQ(tl.duration, 1.25);
  auto at = [&](Real t) {
    Controls c;
    EXPECT_TRUE(resolve_controls(w.rig, w.facs, tl.at(t), &c).ok);
    return c;
  };
  // the key at 0.5 was replaced by the surprise dialed later (key 0.5 again): the second key is surprise
  const std::vector<std::pair<Real, Controls>> expect = {{0.0, k0}, {0.5, k2}, {1.25, k2}};
  for (const auto& [t, c] : expect) {
    const Controls got = at(t);
    EXPECT_EQ(got.contraction, c.contraction) << "t = " << t;
    EXPECT_EQ(got.jaw_deg, c.jaw_deg) << "t = " << t;
  }
  const Controls mid = at(0.25), before = at(0.0), after = at(0.5);
  for (std::size_t i = 0; i < mid.contraction.size(); ++i)
    EXPECT_NEAR(mid.contraction[i], 0.5 * (before.contraction[i] + after.contraction[i]), 1e-12) << w.rig.names[i];
  // played back: the quasi-static frame at a key time is the pose of that key's controls
  const CliRun r = run("animate --script " + dir + "/t.toml --dynamics quasi-static --fps 4 --no-render -o " + dir + "/play/");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir + "/play/frame_000005.obj"));  // t = 0, 0.25, ..., 1.25
  EXPECT_FALSE(fs::exists(dir + "/play/frame_000006.obj"));
  const CliRun again = run("animate --script " + dir + "/t.toml --dynamics quasi-static --fps 4 --no-render -o " + dir + "/again/");
  ASSERT_EQ(again.code, 0) << again.output;
  EXPECT_EQ(read_file(dir + "/play/frame_000005.obj"), read_file(dir + "/again/frame_000005.obj"));  // a take re-plays the same
  EXPECT_FALSE(p.execute("take /nonexistent/dir/t.toml").ok);
  EXPECT_FALSE(p.execute("take t.txt").ok);
}

TEST(PanelMenu, BoundedLinesSurviveLongLinesNulAndMissingNewline) {
  std::string input = std::string(10000, 'y') + "\nmuXscle\r\nlast";
  input[10000 + 3] = '\0';
  std::istringstream in(input);
  std::string line;
  bool too_long = false;
  ASSERT_TRUE(read_bounded_line(in, &line, 4096, &too_long));
  EXPECT_TRUE(too_long);
  EXPECT_EQ(line.size(), 4096u);
  ASSERT_TRUE(read_bounded_line(in, &line, 4096, &too_long));
  EXPECT_FALSE(too_long);
  EXPECT_EQ(line, std::string("mu\0scle", 7));
  ASSERT_TRUE(read_bounded_line(in, &line, 4096, &too_long));
  EXPECT_EQ(line, "last");  // end of input mid-line still yields the line
  EXPECT_FALSE(read_bounded_line(in, &line, 4096, &too_long));
}

// ---------------------------------------------------------------------------------------------
// the program

TEST(PanelCli, ScriptedTerminalSessionEqualsRenderAndEquilibrium) {
  const std::string dir = test_dir();
  const std::string script = dir + "/session.txt";
  write_file(script,
             "# a reproducible session\n"
             "muscle zygomatic_major_left 0.6\n"
             "muscle zygomatic_major_right 55%\n"
             "muscle frontalis_inner_left 0.3\n"
             "jaw 7.5\n"
             "frames 20\n"
             "list\n"
             "still panel.png\n"
             "mesh panel.obj\n"
             "quit\n");
  const CliRun p = run("panel --tui --strict --script " + script + " -o " + dir);
  ASSERT_EQ(p.code, 0) << p.output;
  EXPECT_NE(p.output.find("same as: physface render"), std::string::npos) << p.output;
  const std::string controls =
      "--muscle zygomatic_major_left=0.6 --muscle zygomatic_major_right=0.55 --muscle frontalis_inner_left=0.3 --jaw 7.5";
  ASSERT_EQ(run("render " + controls + " -o " + dir + "/render.png").code, 0);
  ASSERT_EQ(run("equilibrium " + controls + " -o " + dir + "/equilibrium.obj").code, 0);
  Image a, b;
  ASSERT_TRUE(read_png(dir + "/panel.png", &a).ok);
  ASSERT_TRUE(read_png(dir + "/render.png", &b).ok);
  EXPECT_GE(psnr(a, b), 40.0);
  EXPECT_EQ(a.rgb, b.rgb) << "one code path: the same pixels";
  EXPECT_EQ(read_file(dir + "/panel.obj"), read_file(dir + "/equilibrium.obj"));
  const CliRun c = run("compare " + dir + "/panel.obj " + dir + "/equilibrium.obj --tol 0");
  EXPECT_EQ(c.code, 0) << c.output;
}

TEST(PanelCli, ARefinedFaceTakesMoreStepsPerFrameForTheSameSimulatedTime) {
  // --steps-per-frame counts steps of the scene's sim.dt; a refined face steps at sim.dt / 4^refine
  const std::string dir = test_dir();
  write_file(dir + "/two.txt", "frames 2\nhelp\nquit\n");
  const CliRun coarse = run("panel --tui --dynamics dynamic --script " + dir + "/two.txt -o " + dir);
  const CliRun fine = run("panel --tui --dynamics dynamic --script " + dir + "/two.txt --set scene.refine=1 -o " + dir);
  ASSERT_EQ(coarse.code, 0) << coarse.output;
  ASSERT_EQ(fine.code, 0) << fine.output;
  EXPECT_NE(coarse.output.find("(5 steps each)"), std::string::npos) << coarse.output;
  EXPECT_NE(fine.output.find("(20 steps each)"), std::string::npos) << fine.output;
  EXPECT_NE(coarse.output.find("t = 0.20 (10 steps)"), std::string::npos) << coarse.output;
  EXPECT_NE(fine.output.find("t = 0.20 (40 steps)"), std::string::npos) << fine.output;
}

TEST(PanelCli, ScriptErrorsAreReportedAndStrictFails) {
  const std::string dir = test_dir();
  write_file(dir + "/bad.txt", "muscle nope 0.5\njaw 99\nexpression glee\nquit\n");
  CliRun r = run("panel --tui --script " + dir + "/bad.txt -o " + dir);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("unknown muscle 'nope'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("out of range"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("anger, disgust"), std::string::npos) << r.output;
  r = run("panel --tui --strict --script " + dir + "/bad.txt -o " + dir);
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_EQ(run("panel --tui --script /nonexistent/script.txt").code, 2);
}

TEST(PanelCli, GarbageOnTheTerminalEndsCleanlyOnEndOfInput) {
  const std::string dir = test_dir();
  std::mt19937 rng(20260514);
  std::string junk;
  for (int i = 0; i < 50000; ++i) {
    char c = static_cast<char>(rng() & 0xFF);
    if (c == '0' || c == 'q') c = 'x';  // keep "0" and "q" (quit) out, so the menu sees all of it
    junk += c;
  }
  junk += "\n" + std::string(200000, 'z') + "\n";        // a very long line
  junk += "1\nzygomatic_major_left\n0.";                 // end of input mid-command
  write_file(dir + "/junk.bin", junk);
  const CliRun r = run_shell("timeout 120 " + std::string(PHYSFACE_BINARY) + " panel --tui -o " + dir + " < " + dir + "/junk.bin");
  EXPECT_EQ(r.code, 0) << r.output.substr(0, 2000);
  EXPECT_NE(r.output.find("longer than 4096 characters"), std::string::npos);
  EXPECT_NE(r.output.find("(end of input)"), std::string::npos);
  EXPECT_NE(r.output.find("unknown command"), std::string::npos);
  // the same bytes as a script
  const CliRun s = run_shell("timeout 120 " + std::string(PHYSFACE_BINARY) + " panel --tui --script - -o " + dir + " < " + dir + "/junk.bin");
  EXPECT_EQ(s.code, 0) << s.output.substr(0, 2000);
  // an empty input
  const CliRun e = run_shell(std::string(PHYSFACE_BINARY) + " panel --tui < /dev/null");
  EXPECT_EQ(e.code, 0) << e.output;
}

TEST(PanelCli, WithoutADisplayTheWindowModeSaysWhatToDo) {
  const CliRun r = run_shell("env -u DISPLAY " + std::string(PHYSFACE_BINARY) + " panel");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--tui"), std::string::npos) << r.output;
  EXPECT_EQ(run("panel --tui --steps-per-frame 0").code, 2);
  EXPECT_EQ(run("panel --tui --size 3x3").code, 2);
}

// the desktop window: under the caller's display, else a private Xvfb
std::string gui_prefix() {
  const char* d = std::getenv("DISPLAY");
  if (d && *d) return "";
  return "xvfb-run -a -s \"-screen 0 1280x900x24\" ";
}

bool gui_available() {
  const char* d = std::getenv("DISPLAY");
  return (d && *d) || std::system("command -v xvfb-run > /dev/null 2>&1") == 0;
}

TEST(PanelGui, ArrowKeysOrbitUnderTheQtBackendFromEitherWindow) {
  // HighGUI's Qt image view scrolled on the arrows and kept them, and a focused slider of the
  // controls window moved on them instead of the view
  if (!gui_available()) GTEST_SKIP() << "no $DISPLAY and no xvfb-run";
  if (std::system("command -v xdotool > /dev/null 2>&1") != 0) GTEST_SKIP() << "no xdotool (scripts/setup installs it)";
  const std::string dir = test_dir();
  write_file(dir + "/keys.sh",
             "#!/bin/bash\n"
             "\"$1\" panel --quit-after 60 -o \"$2\" > \"$2/out.txt\" 2>&1 &\n"
             "pid=$!\n"
             "face=$(xdotool search --sync --name '^physface panel$' | head -1)\n"
             "controls=$(xdotool search --sync --name '^physface controls$' | head -1)\n"
             "sleep 3\n"
             "xdotool windowfocus --sync $face; xdotool mousemove --window $face 200 200 click 1; sleep 0.5\n"
             "xdotool key --window $face Left Left; sleep 0.5\n"
             "xdotool windowfocus --sync $controls; sleep 0.3; xdotool key Right; sleep 0.5\n"
             "xdotool windowfocus --sync $face; xdotool key --window $face q\n"
             "wait $pid\n");
  const CliRun r = run_shell("timeout 120 " + gui_prefix() + "bash " + dir + "/keys.sh " + PHYSFACE_BINARY + " " + dir);
  const std::string out = read_file(dir + "/out.txt");
  ASSERT_NE(out.find("frames/s displayed"), std::string::npos) << r.output << out;
  // two Lefts turn 5 degrees each, the Right in the controls window turns back 5: no slider moved
  EXPECT_NE(out.find("at the end: view 5,0, controls neutral"), std::string::npos) << out;
}

TEST(PanelGui, ScriptedWindowRendersSavesAndQuits) {
  if (!gui_available()) GTEST_SKIP() << "no $DISPLAY and no xvfb-run: install xvfb (scripts/setup) to test the window";
  const std::string dir = test_dir();
  write_file(dir + "/gui.txt",
             "expression happiness 0.8\n"
             "frames 30\n"
             "muscle zygomatic_major_left 0.9\n"
             "orbit 10 0\n"
             "frames 30\n"
             "still gui.png\n"
             "mesh gui.obj\n"
             "snapshot live.png\n"
             "sync\n"
             "quit\n");
  const CliRun r = run_shell("timeout 300 " + gui_prefix() + PHYSFACE_BINARY + " panel --quit-after 240 --strict --script " +
                             dir + "/gui.txt -o " + dir);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("frames/s displayed"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("--quit-after"), std::string::npos) << "quit by the script, not the timeout: " << r.output;
  // the still equals render with the same controls and view
  ControlRequest req;
  const World& w = face_world();
  req.expressions.push_back({"happiness", 0.8});
  Controls c;
  ASSERT_TRUE(resolve_controls(w.rig, w.facs, req, &c).ok);
  std::string args;
  for (Index i = 0; i < w.rig.n_muscles(); ++i) {
    const Real v = i == w.rig.find("zygomatic_major_left") ? 0.9 : c.contraction[i];
    if (v == 0) continue;
    char buf[64];
    const auto res = std::to_chars(buf, buf + sizeof buf, v);
    args += " --muscle " + w.rig.names[i] + "=" + std::string(buf, res.ptr);
  }
  {
    char buf[64];
    const auto res = std::to_chars(buf, buf + sizeof buf, c.jaw_deg);
    if (c.jaw_deg != 0) args += " --jaw " + std::string(buf, res.ptr);
  }
  ASSERT_EQ(run("render" + args + " --view 10,0 -o " + dir + "/render.png").code, 0);
  Image a, b, live;
  ASSERT_TRUE(read_png(dir + "/gui.png", &a).ok) << r.output;
  ASSERT_TRUE(read_png(dir + "/render.png", &b).ok);
  EXPECT_GE(psnr(a, b), 40.0);
  EXPECT_EQ(a.rgb, b.rgb);
  ASSERT_EQ(run("equilibrium" + args + " -o " + dir + "/equilibrium.obj").code, 0);
  EXPECT_EQ(read_file(dir + "/gui.obj"), read_file(dir + "/equilibrium.obj"));
  // the snapshot shows a face (not just the background) at the live state
  ASSERT_TRUE(read_png(dir + "/live.png", &live).ok);
  EXPECT_EQ(live.width, 512);
  long lit = 0;
  for (std::size_t i = 0; i + 2 < live.rgb.size(); i += 3) lit += live.rgb[i] > 120;
  EXPECT_GT(lit, 512 * 512 / 5) << "skin covers a good part of the frame";
}

TEST(PanelGui, DivergenceIsShownAndResetRecovers) {
  if (!gui_available()) GTEST_SKIP() << "no $DISPLAY and no xvfb-run: install xvfb (scripts/setup) to test the window";
  const std::string dir = test_dir();
  write_file(dir + "/div.txt", "expression surprise\nframes 20\nreset\nframes 1\nquit\n");
  const CliRun r = run_shell("timeout 300 " + gui_prefix() + PHYSFACE_BINARY + " panel --dynamics dynamic --dt 0.4 --quit-after 240 --script " +
                             dir + "/div.txt -o " + dir);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("diverged"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("reset: rest state"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("frames/s displayed"), std::string::npos) << "exited through quit: " << r.output;
}

}  // namespace

namespace physface {
namespace {

// quasi-static live view: the dialed pose is on screen as soon as the solve has run, and it is the
// pose a still of the same controls has
TEST(PanelQuasiStatic, TheLiveViewReachesTheStillsPoseAndFollowsTheSliders) {
  const World& w = face_world();
  PanelOptions po;
  po.quasi_static = true;
  ControlPanel p(w, po);
  ASSERT_TRUE(p.execute("expression surprise").ok);
  int frames = 0;
  const auto t0 = std::chrono::steady_clock::now();
  while (!p.live_settled() && frames < 200) {
    p.advance();
    ++frames;
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(p.live_settled()) << "not solved after " << frames << " frames";
  std::printf("quasi-static: surprise from rest in %d frames of %d iterations, %.3f s\n", frames,
              po.static_iterations_per_frame, seconds);
  SettleResult still;
  ASSERT_TRUE(settle(w, p.request(), &still).ok);
  const Real d = (surface_positions(w.model, p.state()) - surface_positions(w.model, still.state)).colwise().norm().maxCoeff();
  EXPECT_LT(d, 1e-3) << "cm from the still";
  // a settled pose takes no more work; a slider change is solved warm from the pose on screen
  EXPECT_EQ(p.advance(), 0);
  ASSERT_TRUE(p.execute("muscle zygomatic_major_left 0.5").ok);
  int more = 0;
  while (!p.live_settled() && more < 200) {
    p.advance();
    ++more;
  }
  ASSERT_TRUE(p.live_settled());
  EXPECT_LT(more, frames);
  const PanelReply status = p.execute("status");
  EXPECT_NE(status.text.find("quasi-static"), std::string::npos) << status.text;
}

// Resident memory of this process in bytes.
std::size_t resident_bytes() {
  std::ifstream statm("/proc/self/statm");
  std::size_t pages = 0, resident = 0;
  statm >> pages >> resident;
  return resident * static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
}

// A soak of the panel's script mode (issue 23): 10,000 random events as the window sends them
// (slider moves, button presses, keys through panel_key and key_command), each one line through
// the terminal menu in script mode, with a displayed frame after every third as the window draws.
// Half in the quasi-static live view (the default), half in the dynamic one. Memory must stay flat
// (RSS within 5% from event 1,000 to the end) and no setting the panel accepts may trip the watchdog.
TEST(PanelSoak, TenThousandRandomEventsKeepMemoryFlatAndTheWatchdogQuiet) {
  const World& w = face_world();
  const std::string dir = test_dir();
  // a drawer that keeps nothing, so the test itself holds no growing memory
  DrawFn draw = [](const SimState&, const Controls&, const std::string&, Image* out) {
    out->width = out->height = 16;
    out->rgb.assign(16 * 16 * 3, 128);
    return Status::success();
  };
  Saver saver(w, draw);
  std::mt19937 rng(20261220);
  auto pick = [&](int n) { return static_cast<int>(rng() % static_cast<unsigned>(n)); };
  const std::vector<std::string> buttons = {"expression happiness", "expression sadness", "expression surprise",
                                            "expression anger", "expression fear", "expression disgust", "neutral",
                                            "toggle", "reset", "view frontal", "view oblique", "orbit 10 0",
                                            "orbit -10 0", "orbit 0 5", "orbit 0 -5", "symmetric on", "symmetric off"};
  // window key codes: letters, digits, the Qt arrows and Escape's neighbours; quit and the saves
  // (q, Escape, s, m, c) come rarely, below
  const std::vector<int> keys = {' ', 'r', 'n', '0', 'f', 'o', 'h', 'l', 'k', '+', '=', '-', 'a', 'd', 'w', 'x',
                                 '1', '2', '3', '4', '5', '6', 0x01000012, 0x01000013, 0x01000014, 0x01000015, 'z', 0xFF51};
  const std::vector<std::string> rare = {"still", "mesh", "snapshot", "take", "quit", "keys", "unkey", "list", "status"};
  constexpr int kEvents = 10000, kBaselineAt = 1000;
  std::size_t baseline = 0, peak = 0;
  int frames = 0, saves = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int half = 0; half < 2; ++half) {
    PanelOptions po;
    po.quasi_static = half == 0;
    po.folder = dir;
    ControlPanel p(w, po);
    TerminalMenu menu(p, saver, false);
    // the first events save one of each kind, so what a save allocates is in the baseline
    if (half == 0) {
      for (const char* line : {"expression fear", "still", "mesh", "snapshot", "key", "take"}) {
        ASSERT_TRUE(menu.feed(line).ok) << line;
      }
    }
    for (int e = 0; e < kEvents / 2; ++e) {
      std::string line;
      const int kind = pick(1000);
      if (kind < 450) {  // a slider: a muscle, the jaw or the emphasis
        const int which = pick(10);
        if (which < 8) line = "muscle " + w.rig.names[pick(static_cast<int>(w.rig.n_muscles()))] + " " + std::to_string(pick(101)) + "%";
        else if (which == 8) line = "jaw " + std::to_string(static_cast<int>(w.rig.jaw.min_deg) + pick(static_cast<int>(w.rig.jaw.max_deg - w.rig.jaw.min_deg) + 1));
        else line = "emphasis " + std::to_string(pick(201)) + "%";
      } else if (kind < 700) {
        line = buttons[pick(static_cast<int>(buttons.size()))];
      } else if (kind < 997) {
        line = key_command(panel_key(keys[pick(static_cast<int>(keys.size()))]), p);
      } else {
        line = rare[pick(static_cast<int>(rare.size()))];
        saves += line == "still" || line == "mesh" || line == "snapshot";
      }
      if (line.empty()) continue;  // a key that sends nothing (help, an unbound key)
      const PanelReply r = menu.feed(line);
      if (r.quit) continue;  // a script's quit ends a session; the soak goes on with the same panel
      if (e % 3 == 0) {
        p.advance();
        ++frames;
      }
      ASSERT_FALSE(p.diverged()) << "after '" << line << "' (event " << e << "): " << p.divergence();
      ASSERT_TRUE(p.state().x.allFinite()) << line;
      const int done = half * (kEvents / 2) + e + 1;
      if (done == kBaselineAt) baseline = resident_bytes();
      if (done > kBaselineAt) peak = std::max(peak, resident_bytes());
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double growth = static_cast<double>(peak) / static_cast<double>(baseline) - 1.0;
  std::printf("soak: %d events, %d frames, %d random saves in %.1f s; RSS %.1f MB at event %d, peak %.1f MB after (%+.2f%%)\n",
              kEvents, frames, saves, seconds, baseline / 1e6, kBaselineAt, peak / 1e6, 100 * growth);
  EXPECT_LT(growth, 0.05) << "resident memory grew from " << baseline << " to " << peak << " bytes";
}

}  // namespace
}  // namespace physface
