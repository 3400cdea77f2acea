// The command line as a user runs it: goldens, exit codes, messages, no partial output.
#include <gtest/gtest.h>

#include "physface/io/mesh_io.h"

#include "support/cli.h"

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace {

namespace fs = std::filesystem;

using physface::test::CliRun;
constexpr auto run = physface::test::run_physface;

std::string tmp(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / "physface_cli_test";
  fs::create_directories(dir);
  return (dir / name).string();
}

std::string golden(const std::string& name) { return std::string(PHYSFACE_GOLDEN_DIR) + "/" + name; }

int lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

// goldens: equilibria must match within 1e-6 (mesh units) -- far below the equilibrium tolerance
// effect (~1e-4) yet above last-bit differences between builds
TEST(Golden, LatticeEquilibriumMatches) {
  const std::string out = tmp("lattice.obj");
  const CliRun r = run("equilibrium --scene lattice -o " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  const CliRun c = run("compare " + out + " " + golden("lattice.obj") + " --tol 1e-6");
  EXPECT_EQ(c.code, 0) << c.output;
}

TEST(Golden, PatchWithItsMuscleMatches) {
  const std::string out = tmp("patch.obj");
  const CliRun r = run("equilibrium --scene patch --muscle patch_muscle=0.8 -o " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  const CliRun c = run("compare " + out + " " + golden("patch_muscle.obj") + " --tol 1e-6");
  EXPECT_EQ(c.code, 0) << c.output;
}

TEST(Golden, SameInputsGiveIdenticalBits) {
  const std::string a = tmp("det_a.obj"), b = tmp("det_b.obj");
  ASSERT_EQ(run("equilibrium --scene patch --muscle patch_muscle=0.5 -o " + a).code, 0);
  ASSERT_EQ(run("equilibrium --scene patch --muscle patch_muscle=0.5 -o " + b).code, 0);
  std::ifstream fa(a), fb(b);
  std::stringstream sa, sb;
  sa << fa.rdbuf();
  sb << fb.rdbuf();
  EXPECT_EQ(sa.str(), sb.str());
}

TEST(Compare, ExitCodesFollowTheTolerance) {
  const std::string g = golden("lattice.obj");
  EXPECT_EQ(run("compare " + g + " " + g).code, 0);
  EXPECT_EQ(run("compare " + g + " " + golden("patch_muscle.obj")).code, 2);  // different vertex counts
  const std::string rest = tmp("lattice_rest.obj");
  ASSERT_EQ(run("equilibrium --scene lattice --set lattice.gravity=[0.0,0.0,0.0] -o " + rest).code, 0);
  EXPECT_EQ(run("compare " + rest + " " + g + " --tol 1e-6").code, 1);
  EXPECT_EQ(run("compare /nonexistent.obj " + g).code, 2);
}

void expect_clean_failure(const std::string& args, const std::string& must_mention, const std::string& out) {
  fs::remove(out);
  const CliRun r = run(args + " -o " + out);
  EXPECT_EQ(r.code, 2) << args << "\n" << r.output;
  EXPECT_EQ(lines(r.output), 1) << r.output;
  EXPECT_NE(r.output.find(must_mention), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out)) << args;
}

TEST(BadInput, EachGetsOneClearLineExitTwoAndNoOutput) {
  const std::string out = tmp("bad.obj");
  std::ofstream(tmp("notamesh.obj")) << "hello\nworld\n";
  std::ofstream(tmp("nan.obj")) << "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n";
  std::ofstream(tmp("empty.obj")) << "# nothing here\n";
  std::ofstream(tmp("bad_scene.toml")) << "[scene]\nkind = \"lattice\"\n[sim]\ndt = \"fast\"\n";
  std::ofstream(tmp("unknown_key.toml")) << "[scene]\nkind = \"lattice\"\n[sim]\ntimestep = 0.1\n";
  expect_clean_failure("equilibrium --set scene.mesh=\"/nonexistent/face.obj\"", "/nonexistent/face.obj", out);
  expect_clean_failure("equilibrium --set scene.mesh=\"" + tmp("notamesh.obj") + "\"", "notamesh.obj", out);
  expect_clean_failure("equilibrium --set scene.mesh=\"" + tmp("nan.obj") + "\"", "NaN", out);
  expect_clean_failure("equilibrium --set scene.mesh=\"" + tmp("empty.obj") + "\"", "empty.obj", out);
  expect_clean_failure("equilibrium --scene lattice --dt -1", "sim.dt", out);
  expect_clean_failure("equilibrium --scene " + tmp("bad_scene.toml"), "bad_scene.toml:4", out);
  expect_clean_failure("equilibrium --scene " + tmp("unknown_key.toml"), "sim.timestep: unknown key", out);
  expect_clean_failure("equilibrium --scene nosuchscene", "nosuchscene", out);
  expect_clean_failure("equilibrium --scene lattice --integrator rk9", "rk9", out);
  const CliRun r = run("equilibrium --scene lattice -o /nonexistent_dir/out.obj");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("/nonexistent_dir"), std::string::npos) << r.output;
}

// analyze on a file that is no video: one line naming it, exit 2, nothing written, and under the
// sanitizers no leak report. OpenCV's video probing leaks from a plugin module it unloads again;
// only the slow unwinder's stacks reach libopencv_videoio for the suppression (scripts/lsan.supp),
// so this run asks for it (the option means nothing outside a sanitizer build)
TEST(BadInput, AnalyzeOnANonVideoSaysSoWithoutALeak) {
  const std::string text = tmp("text.mp4"), garbage = tmp("garbage.mp4"), out = tmp("nonvideo_out");
  std::ofstream(text) << "not a video at all\n";
  {
    std::ofstream g(garbage, std::ios::binary);
    for (int i = 0; i < 4096; ++i) g.put(static_cast<char>((i * 7919) & 0xff));
  }
  for (const std::string& f : {text, garbage}) {
    fs::remove_all(out);
    const CliRun r = physface::test::run_shell("ASAN_OPTIONS=${ASAN_OPTIONS:-}:fast_unwind_on_malloc=0 " + std::string(PHYSFACE_BINARY) +
                                               " analyze " + f + " --auto-init -o " + out);
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_EQ(lines(r.output), 1) << r.output;
    EXPECT_NE(r.output.find(f + ": cannot be opened as a video"), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(out));
  }
}

// --summary-json: its directory is checked before the run; the mesh and its summary are written
// both or neither
TEST(BadInput, SummaryJsonPathIsCheckedFirstAndWrittenWithTheMesh) {
  const std::string out = tmp("summary.obj"), json = tmp("summary.json");
  for (const std::string bad : {"/nonexistent_dir/s.json", "/proc/physface_summary.json"}) {
    fs::remove(out);
    const CliRun r = run("equilibrium --scene lattice -o " + out + " --summary-json " + bad);
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find(bad), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(out)) << bad;
  }
  fs::remove(json);
  const CliRun r = run("equilibrium --scene lattice -o " + out + " --summary-json " + json);
  ASSERT_EQ(r.code, 0) << r.output;
  ASSERT_TRUE(fs::exists(out));
  std::ifstream f(json);
  std::stringstream text;
  text << f.rdbuf();
  for (const char* key : {"\"steps\"", "\"max_force\"", "\"integrator\": \"rk2-midpoint\""})
    EXPECT_NE(text.str().find(key), std::string::npos) << key << "\n" << text.str();
}

TEST(Info, PrintsNodesSpringsAndElementsPerLayer) {
  const CliRun r = run("info --scene face");
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* s : {"epidermis", "dermis", "subcutaneous", "muscle", "bone", "tetrahedra", "prisms"})
    EXPECT_NE(r.output.find(s), std::string::npos) << s;
  EXPECT_EQ(run("info --help").code, 0);
}

TEST(Watchdog, DivergenceIsReportedAndNothingIsWritten) {
  const std::string out = tmp("diverged.obj");
  fs::remove(out);
  const CliRun r = run("equilibrium --scene lattice --solver dynamic --integrator explicit-euler --dt 2.0 -o " + out);
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("diverged"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("smaller dt"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace

namespace {

class ExpressionGolden : public ::testing::TestWithParam<std::string> {};

// the six expressions at emphasis 1.0 on the default face, same 1e-6 cm tolerance
TEST_P(ExpressionGolden, EquilibriumMatches) {
  const std::string out = tmp("face_" + GetParam() + ".obj");
  const CliRun r = run("equilibrium --scene face --expression " + GetParam() + " -o " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  const CliRun c = run("compare " + out + " " + golden("face_" + GetParam() + ".obj") + " --tol 1e-6");
  EXPECT_EQ(c.code, 0) << c.output;
}

INSTANTIATE_TEST_SUITE_P(Face, ExpressionGolden,
                         ::testing::Values("anger", "disgust", "fear", "happiness", "sadness", "surprise"));

TEST(BadControls, ExitTwoWithTheValidNames) {
  const std::string out = tmp("bad_controls.obj");
  expect_clean_failure("equilibrium --muscle nose_pincher=0.5", "zygomatic_major_left", out);
  expect_clean_failure("equilibrium --muscle zygomatic_major_left=1.5", "out of range", out);
  expect_clean_failure("equilibrium --expression boredom", "happiness", out);
  expect_clean_failure("equilibrium --au 99", "valid", out);
  expect_clean_failure("equilibrium --jaw 80", "out of range", out);
  expect_clean_failure("equilibrium --expression happiness:7", "out of range", out);
}

TEST(Muscles, ListsMusclesActionUnitsAndExpressions) {
  const CliRun r = run("muscles");
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* s : {"zygomatic_major_left", "orbicularis_oris", "sphincter", "sheet", "AU  12", "happiness", "not expressed",
                        "orbicularis_oculi_upper_lid_left", "AU  43  Eyes closed", "AU  45  Blink",
                        "eyes: 2 eyeballs", "14 margin pairs"})
    EXPECT_NE(r.output.find(s), std::string::npos) << s;
}

TEST(Fig4, PatchWithOneLinearMuscleDeforms) {
  // Fig. 4: the muscle (attachment (-1, 0, 0), emergence (4, 0, -1), radius 2.5) drags the skin of its
  // zone toward the emergence and into the tissue, the skin just ahead of the zone bunches up into a
  // bulge, and the skin near the bone end barely moves. Measured on the midline (y = 0), cm: the zone
  // 0.20-0.25 along +x and 0.2-0.3 down, the bulge at x = 1 0.17 up, x >= 3 under 0.03
  using namespace physface;
  const std::string out = tmp("fig4.obj"), rest = tmp("fig4_rest.obj");
  ASSERT_EQ(run("equilibrium --scene patch --muscle patch_muscle=1.0 -o " + out).code, 0);
  ASSERT_EQ(run("equilibrium --scene patch -o " + rest).code, 0);
  TriMesh moved, still;
  std::vector<std::string> warnings;
  ASSERT_TRUE(read_mesh(out, &moved, warnings).ok);
  ASSERT_TRUE(read_mesh(rest, &still, warnings).ok);
  ASSERT_EQ(moved.n_vertices(), still.n_vertices());
  auto motion_at = [&](Real x) {  // the midline vertex at (x, 0)
    for (Index v = 0; v < still.n_vertices(); ++v)
      if ((still.vertices.col(v) - Vec3(x, 0, 0)).norm() < 1e-6) return Vec3(moved.vertices.col(v) - still.vertices.col(v));
    ADD_FAILURE() << "no vertex at x = " << x;
    return Vec3(Vec3::Zero());
  };
  for (Real x : {-2.0, -1.0, 0.0}) {
    SCOPED_TRACE(x);
    EXPECT_GT(motion_at(x).x(), 0.15);   // toward the emergence
    EXPECT_LT(motion_at(x).z(), -0.15);  // and into the tissue
  }
  EXPECT_GT(motion_at(1.0).z(), 0.1);  // the bulge ahead of the zone
  for (Real x : {3.0, 4.0, 5.0}) EXPECT_LT(motion_at(x).norm(), 0.05) << x;
  const CliRun c = run("compare " + out + " " + golden("lattice.obj"));
  EXPECT_EQ(c.code, 2);  // different meshes entirely: sanity of the fixture
}

}  // namespace

namespace {

TEST(Bench, QuickRunWritesItsTables) {
  const std::string dir = tmp("bench_out");
  fs::create_directories(dir);
  const CliRun r = run("bench --quick --scenes lattice -o " + dir);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir + "/results.md"));
  EXPECT_TRUE(fs::exists(dir + "/results.json"));
  EXPECT_NE(r.output.find("plain reference rk2"), std::string::npos) << r.output;
}

}  // namespace

namespace {

std::string read_all(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

// the static solve (the default), Newton and a tightly converged dynamic relaxation find one equilibrium
TEST(Solver, StaticNewtonAndATightDynamicSettleAgree) {
  const std::string s = tmp("anger_static.obj"), n = tmp("anger_newton.obj"), d = tmp("anger_tight.obj");
  const CliRun rs = run("equilibrium --expression anger -o " + s);
  ASSERT_EQ(rs.code, 0) << rs.output;
  EXPECT_NE(rs.output.find("with static in"), std::string::npos) << rs.output;
  // newton to the static path's polish tolerance: both then stand on the minimum itself
  ASSERT_EQ(run("equilibrium --expression anger --solver newton --set equilibrium.static_tol_force=1e-10 -o " + n).code, 0);
  ASSERT_EQ(run("equilibrium --expression anger --solver dynamic --set equilibrium.tol_force=1e-7 "
                "--set equilibrium.tol_speed=1e-6 --set equilibrium.max_time=4000.0 -o " + d).code, 0);
  EXPECT_EQ(run("compare " + s + " " + n + " --tol 1e-8").code, 0);  // measured 1.7e-16 cm
  EXPECT_EQ(run("compare " + s + " " + d + " --tol 1e-4").code, 0);  // measured 2.9e-6 cm
}

TEST(Solver, AStaticSolveThatDoesNotConvergeFallsBackToTheDynamicRelaxationAndSaysSo) {
  const std::string out = tmp("fallback.obj"), json = tmp("fallback.json");
  const CliRun r = run("equilibrium --expression happiness --solver newton --set equilibrium.load_steps=1 "
                       "--set equilibrium.static_tol_force=1e-300 -o " + out + " --summary-json " + json);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("load step 1/1: static solve"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("fell back to dynamic relaxation"), std::string::npos) << r.output;
  const std::string j = read_all(json);
  EXPECT_NE(j.find("\"fell_back\": true"), std::string::npos) << j;
  EXPECT_NE(j.find("\"solver\": \"dynamic\""), std::string::npos) << j;
  EXPECT_EQ(run("equilibrium --solver bogus -o " + out).code, 2);
}

// hostile arguments (issue 23): one line, exit 2 (or the watchdog's 3), nothing written
TEST(HostileArguments, AreRefusedUpFrontWithOneLineAndNoOutput) {
  const std::string out = tmp("hostile.obj");
  fs::remove(out);
  struct Case {
    std::string args;
    int code;
    const char* says;
  };
  const std::vector<Case> cases = {
      {"equilibrium --jaw '' -o " + out, 2, "--jaw: '' is not a finite number"},
      {"equilibrium --jaw nan -o " + out, 2, "--jaw: 'nan' is not a finite number"},
      {"equilibrium --dt 0 -o " + out, 2, "sim.dt: 0 is out of range"},
      {"equilibrium --dt -0 -o " + out, 2, "sim.dt: -0 is out of range"},
      {"equilibrium -o " + out + " --summary-json " + out, 2, "the same file as the output"},
      {"equilibrium --solver dynamic --dt 1e-300 -o " + out, 2, "steps, more than sim.max_steps = 10000000"},
      // the budget counts max_time too (a 1e-7 ramp alone is 5e6 steps), and it is the scene's to set
      {"equilibrium --solver dynamic --dt 1e-7 -o " + out, 2, "could take 4.005e+09 steps, more than sim.max_steps"},
      {"equilibrium --solver dynamic --set sim.max_steps=1000 -o " + out, 2, "could take 20025 steps, more than sim.max_steps = 1000"},
      {"animate --no-render --script " + std::string(PHYSFACE_ASSET_DIR) + "/scripts/smile_then_surprise.toml --dt 1e-300 -o " + out + "/", 2,
       "script.duration 3 at a step of 1e-300 is 3e+300 steps, more than sim.max_steps"},
      {"equilibrium --solver dynamic --dt 0.2 --set equilibrium.ramp_time=50.0 --expression surprise -o " + out, 3,
       "diverged at step 10"},
      {"compare " + golden("lattice.obj") + " " + golden("lattice.obj") + " --tol nan", 2, "--tol nan: must be a finite"},
      {"compare " + golden("lattice.obj") + " " + golden("lattice.obj") + " --tol -1", 2, "must be a finite distance >= 0"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.args);
    const CliRun q = run(c.args);
    EXPECT_EQ(q.code, c.code) << q.output;
    EXPECT_NE(q.output.find(c.says), std::string::npos) << q.output;
    EXPECT_FALSE(fs::exists(out));
  }
  // a directory where a TOML file belongs, and an animation's output directory not made for nothing
  const std::string anim = tmp("hostile_anim");
  fs::remove_all(anim);
  const CliRun a = run("animate --script " + fs::temp_directory_path().string() + " -o " + anim + "/");
  EXPECT_EQ(a.code, 2) << a.output;
  EXPECT_NE(a.output.find("is a directory, not a TOML file"), std::string::npos) << a.output;
  EXPECT_FALSE(fs::exists(anim));
  // a bad --mesh-out is found before the still is drawn
  const std::string png = tmp("hostile.png");
  fs::remove(png);
  const CliRun m = run("render --mesh-out " + tmp("x.txt") + " -o " + png);
  EXPECT_EQ(m.code, 2) << m.output;
  EXPECT_FALSE(fs::exists(png));
  // a report that cannot be written is a failure
  std::string to_full = "(";  // a subshell, so that its stderr still reaches the test
  to_full += PHYSFACE_BINARY;
  to_full += " info > /dev/full)";
  const CliRun full = physface::test::run_shell(to_full);
  EXPECT_EQ(full.code, 2) << full.output;
  EXPECT_NE(full.output.find("could not write to standard output"), std::string::npos) << full.output;
}

namespace {

std::string write_file(const std::string& name, const std::string& text) {
  const std::string path = tmp(name);
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

std::string read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// a copy of the default scene whose muscle or FACS file is `muscles` / `facs` (absolute paths)
std::string scene_with(const std::string& name, const std::string& muscles, const std::string& facs) {
  std::string text = read_file(std::string(PHYSFACE_ASSET_DIR) + "/scenes/face.toml");
  const std::string assets = PHYSFACE_ASSET_DIR;
  auto replace = [&](const std::string& from, const std::string& to) {
    const std::size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) text.replace(at, from.size(), to);
  };
  replace("\"../faces/", "\"" + assets + "/faces/");
  replace("\"../muscles/default.toml\"", "\"" + muscles + "\"");
  replace("\"../facs/action_units.toml\"", "\"" + facs + "\"");
  return write_file(name, text);
}

void expect_refused(const std::string& args, const std::string& says) {
  SCOPED_TRACE(args);
  const CliRun r = run(args);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find(says), std::string::npos) << r.output;
  EXPECT_EQ(lines(r.output), 1) << r.output;
}

}  // namespace

// Issue 23's remaining holes, each reproduced first: whole numbers only, ids never wrapped, script
// times in range, batch names and views and the output directory checked before any work, and a
// cache that never overwrites a file it did not write.
TEST(HostileFiles, StrictKeysIdsTimesNamesAndOutputs) {
  const std::string assets = PHYSFACE_ASSET_DIR;
  const std::string muscles = assets + "/muscles/default.toml", facs = assets + "/facs/action_units.toml";
  // "12abc" is not AU 12, in an expression's aus or in [au]
  {
    std::string text = read_file(facs);
    const std::size_t at = text.find("aus = { 6 = 1.0, 12 = 1.0");
    ASSERT_NE(at, std::string::npos);
    text.replace(at, std::string("aus = { 6 = 1.0, 12 = 1.0").size(), "aus = { 6 = 1.0, 12abc = 1.0");
    const std::string scene = scene_with("au_key_scene.toml", muscles, write_file("au_key.toml", text));
    expect_refused("muscles --scene " + scene, "12abc: action units are keyed by their number");
  }
  // a vertex id of 2^32 + 61 is refused, not read as vertex 61
  {
    std::string text = read_file(muscles);
    const std::size_t at = text.find("attachment_vertex = 291");
    ASSERT_NE(at, std::string::npos);
    text.replace(at, std::string("attachment_vertex = 291").size(), "attachment_vertex = 4294967357");
    const std::string scene = scene_with("vertex_id_scene.toml", write_file("vertex_id.toml", text), facs);
    expect_refused("muscles --scene " + scene, "4294967357 is out of range for an index");
  }
  // animation script times: no negative release, no end without a release, nothing beyond an hour
  const std::string anim = tmp("hostile_times");
  fs::remove_all(anim);
  const std::string head = "[script]\nduration = 1.0\n[[event]]\nexpression = \"happiness\"\n";
  expect_refused("animate --no-render --script " + write_file("t1.toml", head + "start = 0.1\napex = 0.3\nrelease = -5\n") + " -o " + anim + "/",
                 "release: -5 is out of range");
  expect_refused("animate --no-render --script " + write_file("t2.toml", head + "start = 0.1\napex = 0.5\nend = 0.2\n") + " -o " + anim + "/",
                 "end needs a release");
  expect_refused("animate --no-render --script " + write_file("t3.toml", head + "start = 1e308\n") + " -o " + anim + "/",
                 "start: 1e+308 is out of range");
  EXPECT_FALSE(fs::exists(anim));
  // batch: a NUL in a name, a bad view in the last still, an output directory that takes no files;
  // all refused before the first still is rendered
  const std::string dir = tmp("hostile_batch");
  fs::remove_all(dir);
  fs::create_directories(dir);
  expect_refused("batch " + write_file("nul.toml", std::string("[[still]]\nname = \"a\\u0000b\"\n")) + " -o " + dir,
                 "still.name: contains a control character (code 0)");
  expect_refused("batch " + write_file("view.toml", "[[still]]\nname = \"first\"\n[[still]]\nname = \"second\"\nview = \"sideways\"\n") +
                     " -o " + dir,
                 "still 'second': view:");
  EXPECT_TRUE(fs::is_empty(dir));
  expect_refused("batch " + std::string(PHYSFACE_TEST_DATA) + "/batch/four.toml -o /proc", "/proc: cannot create files in the output directory");
  // analyze: --response never replaces a file that is not its cache; --contours and --camera name files
  const std::string frames = tmp("hostile_frames");
  fs::remove_all(frames);
  fs::create_directories(frames);
  for (const char* f : {"/a.png", "/b.png"}) fs::copy_file(std::string(PHYSFACE_TEST_DATA) + "/analysis/astronaut.png", frames + f);
  const std::string video = write_file("my_video.mp4", "five kilobytes of the user's own video");
  expect_refused("analyze " + frames + " --auto-init --response " + video + " -o " + tmp("hostile_out"), "refusing to overwrite it");
  EXPECT_EQ(read_file(video), "five kilobytes of the user's own video");
  expect_refused("analyze " + frames + " --contours " + frames + " -o " + tmp("hostile_out"), "is a directory, expected a JSON file");
  expect_refused("analyze " + frames + " --auto-init --camera " + frames + " -o " + tmp("hostile_out"), "is a directory, expected a JSON file");
  EXPECT_FALSE(fs::exists(tmp("hostile_out")));
}

// What scripts/fuzz found, kept found: each file in tests/data/fuzz-finds/HARNESS/ goes through the
// command that reads that kind of file, and must get one line of error and exit 2, with nothing
// written (docs/robustness.md, "Fuzzing").
TEST(FuzzFinds, EachGivesOneLineAndExitTwo) {
  const std::string assets = PHYSFACE_ASSET_DIR;
  const std::string muscles = assets + "/muscles/default.toml", facs = assets + "/facs/action_units.toml";
  const fs::path root = fs::path(PHYSFACE_TEST_DATA) / "fuzz-finds";
  int n = 0;
  for (const auto& kind : fs::directory_iterator(root)) {
    if (!kind.is_directory()) continue;
    const std::string harness = kind.path().filename().string();
    for (const auto& entry : fs::directory_iterator(kind.path())) {
      const std::string f = entry.path().string();
      const std::string out = tmp("fuzz_find_out");
      fs::remove_all(out);
      std::string args;
      if (harness == "scene") args = "info --scene " + f;
      else if (harness == "muscles") args = "info --scene " + scene_with("fuzz_find_scene.toml", f, facs);
      else if (harness == "facs") args = "info --scene " + scene_with("fuzz_find_scene.toml", muscles, f);
      else if (harness == "timeline") args = "animate --no-render --script " + f + " -o " + out + "/";
      else if (harness == "batch") args = "batch " + f + " -o " + tmp("");
      else FAIL() << "no command for the fuzz finds of '" << harness << "'";
      SCOPED_TRACE(f);
      const CliRun r = run(args);
      EXPECT_EQ(r.code, 2) << r.output;
      EXPECT_EQ(lines(r.output), 1) << r.output;
      EXPECT_FALSE(fs::exists(out));
      ++n;
    }
  }
  EXPECT_GE(n, 1);
}

#include "physface/core/suggest.h"

// A typo gets the name it was meant to be (issue 22): commands, options, expressions, muscles, and
// a muscle without its side gets both sides. One line, exit 2.
TEST(Typos, GetDidYouMean) {
  const std::string out = tmp("typo.png");
  fs::remove(out);
  struct Case {
    std::string args, says;
  };
  const std::vector<Case> cases = {
      {"rendr -o " + out, "'rendr' is not a command; did you mean 'render'?"},
      {"qwerty", "'qwerty' is not a command; commands: info, equilibrium"},
      {"render --expresion happiness -o " + out, "did you mean --expression?"},
      {"render --expression hapiness -o " + out, "unknown expression 'hapiness'; did you mean 'happiness'?"},
      {"render --muscle zygomatic_major=0.5 -o " + out, "did you mean 'zygomatic_major_left' or 'zygomatic_major_right'?"},
      {"render --muscle zygomatic_majr_left=0.5 -o " + out, "did you mean 'zygomatic_major_left'?"},
      {"render --au 19 -o " + out, "unknown action unit 19; did you mean AU 18 (Lip pucker) or AU 20 (Lip stretcher)?"},
      {"render --au 44 -o " + out, "did you mean AU 43 (Eyes closed) or AU 45 (Blink)?"},
      {"render --au 28 -o " + out, "AU 28 has no actuator"},
      {"render --muscle zygomatic_major_left=50 -o " + out, "contraction 50 is out of range [0, 1]"},
      {"render --muscle zygomatic_major_left=x% -o " + out, "not a number (or a percentage, 50%)"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.args);
    const CliRun r = run(c.args);
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find(c.says), std::string::npos) << r.output;
    EXPECT_EQ(lines(r.output), 1) << r.output;
    EXPECT_FALSE(fs::exists(out));
  }
  // percentages are read as the panel reads them: 50% is 0.5, 150% emphasis is 1.5
  const std::string a = tmp("percent_a.obj"), b = tmp("percent_b.obj");
  ASSERT_EQ(run("equilibrium --muscle zygomatic_major_left=50% --expression happiness:150% --au 4:25% -o " + a).code, 0);
  ASSERT_EQ(run("equilibrium --muscle zygomatic_major_left=0.5 --expression happiness:1.5 --au 4:0.25 -o " + b).code, 0);
  EXPECT_EQ(run("compare " + a + " " + b + " --tol 0").code, 0);
  // the distance itself, and nothing suggested when nothing is near
  EXPECT_EQ(physface::edit_distance("kitten", "sitting"), 3u);
  EXPECT_EQ(physface::edit_distance("Render", "render"), 0u);
  EXPECT_EQ(physface::did_you_mean("xyzzy", {"render", "batch"}), "");
  EXPECT_EQ(physface::did_you_mean("bach", {"render", "batch"}), "; did you mean 'batch'?");
}
