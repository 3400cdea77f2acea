// Stills, batches, animations and the demo from the command line.
#include <gtest/gtest.h>

#include <gif_lib.h>

#include "support/cli.h"

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "physface/io/image_io.h"
#include "physface/io/mesh_io.h"
#include "physface/io/timeline_io.h"

namespace {

namespace fs = std::filesystem;
using physface::Image;

using Out = physface::test::CliRun;
constexpr auto sh = physface::test::run_physface;

std::string dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / "physface_render_cli_test" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

Image load(const std::string& path) {
  Image im;
  EXPECT_TRUE(physface::read_png(path, &im).ok) << path;
  return im;
}

std::string bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// golden stills: PSNR >= 35 dB against tests/golden (llvmpipe is deterministic on one machine;
// the margin absorbs Mesa/LLVM version differences in rasterisation)
constexpr double kGoldenPsnr = 35.0;

TEST(RenderCli, GoldenStillsMatchByPsnr) {
  const std::string d = dir("golden");
  struct Case { std::string args, golden; };
  for (const Case& c : {Case{"--view frontal", "still_relaxed_frontal.png"},
                        Case{"--expression happiness --view oblique", "still_happiness_oblique.png"}}) {
    const std::string out = d + "/" + c.golden;
    const Out r = sh("render " + c.args + " --size 256x256 -o " + out);
    ASSERT_EQ(r.code, 0) << r.output;
    const double p = physface::psnr(load(out), load(std::string(PHYSFACE_GOLDEN_DIR) + "/" + c.golden));
    EXPECT_GE(p, kGoldenPsnr) << c.golden;
  }
}

TEST(RenderCli, ARefinedFaceLooksLikeTheInputFaceWithItsJawEyesAndTeeth) {
  // the refined face opens its jaw like the input mesh and keeps the eyes and teeth (the decor
  // sits on the input's vertices, which keep their ids): its still is close to the unrefined one,
  // and much closer than the unrefined face with the mouth closed
  const std::string d = dir("refined");
  ASSERT_EQ(sh("render --jaw 14 --size 256x256 -o " + d + "/coarse.png").code, 0);
  ASSERT_EQ(sh("render --size 256x256 -o " + d + "/closed.png").code, 0);
  const Out r = sh("render --jaw 14 --set scene.refine=1 --size 256x256 -o " + d + "/fine.png");
  ASSERT_EQ(r.code, 0) << r.output;
  const Image fine = load(d + "/fine.png");
  const double same = physface::psnr(fine, load(d + "/coarse.png")), closed = physface::psnr(fine, load(d + "/closed.png"));
  EXPECT_GE(same, 28.0);  // measured 31.3 dB
  EXPECT_GE(same, closed + 6.0);  // measured 21.8 dB against the closed mouth
}

TEST(RenderCli, TheSameStillTwiceIsIdentical) {
  const std::string d = dir("twice");
  ASSERT_EQ(sh("render --expression anger --size 200x160 -o " + d + "/a.png").code, 0);
  ASSERT_EQ(sh("render --expression anger --size 200x160 -o " + d + "/b.png").code, 0);
  EXPECT_EQ(bytes(d + "/a.png"), bytes(d + "/b.png"));
  const Image a = load(d + "/a.png");
  EXPECT_EQ(a.width, 200);
  EXPECT_EQ(a.height, 160);
}

TEST(RenderCli, FrontalSymmetricExpressionIsMirrorSymmetric) {
  const std::string d = dir("mirror");
  ASSERT_EQ(sh("render --expression surprise --size 256x256 -o " + d + "/s.png").code, 0);
  const Image im = load(d + "/s.png");
  double diff = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x)
      for (int c = 0; c < 3; ++c)
        diff += std::abs(im.rgb[3 * (y * im.width + x) + c] - im.rgb[3 * (y * im.width + (im.width - 1 - x)) + c]);
  // mean absolute difference per channel below one grey level
  EXPECT_LT(diff / (3.0 * im.width * im.height), 1.0);
}

TEST(RenderCli, ShardsTogetherGiveExactlyTheUnshardedBatch) {
  const std::string whole = dir("whole"), parts = dir("parts");
  const std::string batch = std::string(PHYSFACE_TEST_DATA) + "/batch/four.toml";
  ASSERT_EQ(sh("batch " + batch + " --size 128x128 -o " + whole).code, 0);
  ASSERT_EQ(sh("batch " + batch + " --size 128x128 --shard 1/2 -o " + parts).code, 0);
  ASSERT_EQ(sh("batch " + batch + " --size 128x128 --shard 2/2 --jobs 2 -o " + parts).code, 0);
  int n = 0;
  for (const auto& e : fs::directory_iterator(whole)) {
    ++n;
    const std::string other = parts + "/" + e.path().filename().string();
    ASSERT_TRUE(fs::exists(other)) << other;
    EXPECT_EQ(bytes(e.path().string()), bytes(other)) << e.path();
  }
  EXPECT_EQ(n, 4);
  EXPECT_EQ(std::distance(fs::directory_iterator(parts), fs::directory_iterator{}), 4);
}

TEST(RenderCli, BadInputGetsOneLineExitTwoAndNoPng) {
  const std::string d = dir("bad");
  std::ofstream(d + "/broken.toml") << "[[still]]\nname = \"a\"\nexpression = 3\n";
  std::ofstream(d + "/unknown.toml") << "[[still]]\nname = \"a\"\nsmile = true\n";
  struct Case { std::string args, mention; };
  for (const Case& c : {Case{"render -o /nonexistent_dir/x.png", "/nonexistent_dir"},
                        Case{"render --size 0x0 -o " + d + "/x.png", "--size"},
                        Case{"render --size 100000x10 -o " + d + "/x.png", "--size"},
                        Case{"render --view sideways -o " + d + "/x.png", "sideways"},
                        Case{"render --debug xray -o " + d + "/x.png", "xray"},
                        Case{"batch " + d + "/broken.toml -o " + d, "broken.toml:3"},
                        Case{"batch " + d + "/unknown.toml -o " + d, "smile"},
                        Case{"batch " + d + "/missing.toml -o " + d, "missing.toml"},
                        Case{"batch " + d + "/broken.toml -o /nonexistent_dir", "/nonexistent_dir"}}) {
    const Out r = sh(c.args);
    EXPECT_EQ(r.code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.mention), std::string::npos) << c.args << "\n" << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  }
  for (const auto& e : fs::directory_iterator(d)) EXPECT_NE(e.path().extension(), ".png") << e.path();
}

TEST(RenderCli, DebugViewsDraw) {
  const std::string d = dir("debug");
  for (const char* v : {"wireframe", "layers", "muscles", "strain"}) {
    const Out r = sh(std::string("render --au 12 --size 128x128 --debug ") + v + " -o " + d + "/" + v + ".png");
    EXPECT_EQ(r.code, 0) << v << r.output;
  }
  // each debug view differs from the others
  EXPECT_NE(bytes(d + "/wireframe.png"), bytes(d + "/layers.png"));
  EXPECT_NE(bytes(d + "/muscles.png"), bytes(d + "/strain.png"));
}

TEST(AnimateCli, WritesAFrameEveryNStepsAndMeshesWithoutGl) {
  const std::string d = dir("anim");
  std::ofstream(d + "/s.toml") << "[script]\nduration = 0.4\nframe_every = 5\n[[event]]\nau = 12\nstart = 0.0\napex = 0.2\n";
  const Out r = sh("animate --script " + d + "/s.toml --size 96x96 --meshes -o " + d + "/out/");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(d + "/out/frame_000004.png"));  // 20 steps / 5 + the first frame
  EXPECT_TRUE(fs::exists(d + "/out/frame_000004.obj"));
  EXPECT_FALSE(fs::exists(d + "/out/frame_000005.png"));
  const Out m = sh("animate --script " + d + "/s.toml --no-render -o " + d + "/meshes/");
  ASSERT_EQ(m.code, 0) << m.output;
  EXPECT_TRUE(fs::exists(d + "/meshes/frame_000004.obj"));
  EXPECT_FALSE(fs::exists(d + "/meshes/frame_000000.png"));
  // frame_every counts steps of the scene's sim.dt: the refined face (dt / 4) gives the same frames
  const Out f = sh("animate --script " + d + "/s.toml --no-render --set scene.refine=1 -o " + d + "/fine/");
  ASSERT_EQ(f.code, 0) << f.output;
  EXPECT_TRUE(fs::exists(d + "/fine/frame_000004.obj"));
  EXPECT_FALSE(fs::exists(d + "/fine/frame_000005.obj"));
  // an unknown format, or a name without an extension, is refused, not made into a directory of
  // frames; the case of .MP4 does not matter
  const Out webm = sh("animate --script " + d + "/s.toml -o " + d + "/clip.webm");
  EXPECT_EQ(webm.code, 2) << webm.output;
  EXPECT_NE(webm.output.find("'.webm' is not a format animate writes"), std::string::npos) << webm.output;
  EXPECT_FALSE(fs::exists(d + "/clip.webm"));
  const Out bare = sh("animate --script " + d + "/s.toml -o " + d + "/frames");
  EXPECT_EQ(bare.code, 2) << bare.output;
  EXPECT_NE(bare.output.find("no extension"), std::string::npos) << bare.output;
  EXPECT_NE(bare.output.find("frames/) for PNG frames"), std::string::npos) << bare.output;
  EXPECT_FALSE(fs::exists(d + "/frames"));
  const Out upper = sh("animate --script " + d + "/s.toml --size 64x64 -o " + d + "/clip.MP4");
  EXPECT_EQ(upper.code, 0) << upper.output;
  EXPECT_TRUE(fs::is_regular_file(d + "/clip.MP4"));
  std::ofstream(d + "/bad.toml") << "[script]\nduration = 1.0\n[[event]]\nmuscle = \"no_such\"\n";
  const Out b = sh("animate --script " + d + "/bad.toml -o " + d + "/x/");
  EXPECT_EQ(b.code, 2);
  EXPECT_NE(b.output.find("bad.toml:3"), std::string::npos) << b.output;
}

// the MP4's H.264 profile (its avcC box): 66, 77 and 100 (baseline, main, high) code 4:2:0 only,
// the yuv420p browsers play; -1 if there is no avcC
int h264_profile(const std::string& path) {
  const std::string b = bytes(path);
  const auto at = b.find("avcC");
  return at == std::string::npos || at + 6 >= b.size() ? -1 : static_cast<unsigned char>(b[at + 5]);
}

// the GIF's frame delays in 1/100 s (giflib)
std::vector<int> gif_delays(const std::string& path) {
  int error = 0;
  GifFileType* g = DGifOpenFileName(path.c_str(), &error);
  std::vector<int> delays;
  if (!g) return delays;
  if (DGifSlurp(g) == GIF_OK)
    for (int k = 0; k < g->ImageCount; ++k) {
      GraphicsControlBlock gcb;
      delays.push_back(DGifSavedExtensionToGCB(g, k, &gcb) == GIF_OK ? gcb.DelayTime : -1);
    }
  DGifCloseFile(g, &error);
  return delays;
}

TEST(AnimateCli, ClipsPlayInRealTimeAsH264AndGifWithSpeedForSlowMotion) {
  const std::string d = dir("anim_video");
  // 0.4 s; a frame every 5 steps of dt 0.02 = 0.1 s: 10 frames/s is the script's real time
  std::ofstream(d + "/s.toml") << "[script]\nduration = 0.4\nframe_every = 5\n[[event]]\nau = 12\nstart = 0.0\napex = 0.2\n";
  const Out mp4 = sh("animate --script " + d + "/s.toml --size 64x64 -o " + d + "/clip.mp4");
  ASSERT_EQ(mp4.code, 0) << mp4.output;
  EXPECT_NE(mp4.output.find("H.264"), std::string::npos) << mp4.output;
  EXPECT_NE(mp4.output.find("5 frames at 10.00 frames/s play 0.50 s, real time"), std::string::npos) << mp4.output;
  const int profile = h264_profile(d + "/clip.mp4");
  EXPECT_TRUE(profile == 66 || profile == 77 || profile == 100) << "H.264 profile " << profile;
  // --fps sets the rate, not the speed: 25 frames/s sample every 0.04 s of the same 0.4 s
  const Out fast = sh("animate --script " + d + "/s.toml --size 64x64 --fps 25 -o " + d + "/clip25.mp4");
  ASSERT_EQ(fast.code, 0) << fast.output;
  EXPECT_NE(fast.output.find("11 frames at 25.00 frames/s play 0.44 s, real time"), std::string::npos) << fast.output;
  // GIF: 30 frames/s is 3.33 hundredths a frame, so the delays alternate and keep the total
  const Out gif = sh("animate --script " + d + "/s.toml --size 48x48 --fps 30 -o " + d + "/clip.GIF");
  ASSERT_EQ(gif.code, 0) << gif.output;
  EXPECT_NE(gif.output.find("animated GIF"), std::string::npos) << gif.output;
  const std::vector<int> delays = gif_delays(d + "/clip.GIF");
  ASSERT_EQ(delays.size(), 13u);  // t = 0, 1/30, ..., 12/30 <= 0.4
  int total = 0;
  for (int x : delays) {
    EXPECT_TRUE(x == 3 || x == 4) << x;
    total += x;
  }
  EXPECT_EQ(total, 43);  // 13 frames / 30 per second, in hundredths
  // slow motion: half speed takes twice the frames at the same rate
  const Out slow = sh("animate --script " + d + "/s.toml --size 48x48 --speed 0.5 -o " + d + "/slow.gif");
  ASSERT_EQ(slow.code, 0) << slow.output;
  EXPECT_NE(slow.output.find("slow motion x0.5"), std::string::npos) << slow.output;
  EXPECT_EQ(gif_delays(d + "/slow.gif").size(), 9u);  // 0.4 s at 0.05 s of script per frame, both ends
  // quasi-static takes the same rate and speed
  const Out qs = sh("animate --script " + d + "/s.toml --dynamics quasi-static --fps 10 --speed 2 --no-render -o " + d + "/qs/");
  ASSERT_EQ(qs.code, 0) << qs.output;
  EXPECT_TRUE(fs::exists(d + "/qs/frame_000002.obj"));  // t = 0, 0.2, 0.4
  EXPECT_FALSE(fs::exists(d + "/qs/frame_000003.obj"));
  // a run the watchdog stops leaves no partial clip
  std::ofstream(d + "/div.toml") << "[script]\nduration = 600.0\nframe_every = 5\n[[event]]\nexpression = \"surprise\"\n"
                                    "start = 0.0\napex = 0.2\n";
  for (const char* clip : {"/div.gif", "/div.mp4"}) {
    const Out div = sh("animate --script " + d + "/div.toml --dt 5 --size 48x48 -o " + d + clip);
    EXPECT_EQ(div.code, 3) << div.output;
    EXPECT_NE(div.output.find("diverged"), std::string::npos) << div.output;
    EXPECT_FALSE(fs::exists(d + clip)) << clip;
  }
  for (const std::string bad : {"--speed 0", "--speed 101", "--fps 300"}) {
    const Out r = sh("animate --script " + d + "/s.toml " + bad + " -o " + d + "/bad.gif");
    EXPECT_EQ(r.code, 2) << bad << r.output;
    EXPECT_FALSE(fs::exists(d + "/bad.gif")) << bad;
  }
}

// quasi-static: a frame every 1/fps of the script's time, each the equilibrium at its time, so the
// apex pose is on screen at the apex and matches the still of the same controls
TEST(AnimateCli, QuasiStaticFramesAreEquilibriaAtTheirTimes) {
  const std::string d = dir("anim_qs");
  std::ofstream(d + "/s.toml") << "[script]\nduration = 0.4\nframe_every = 5\n[[event]]\nau = 12\nstart = 0.0\napex = 0.2\n";
  const Out r = sh("animate --script " + d + "/s.toml --dynamics quasi-static --fps 10 --no-render -o " + d + "/out/");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("5 frames at 10 frames/s"), std::string::npos) << r.output;  // t = 0, 0.1, ..., 0.4
  EXPECT_TRUE(fs::exists(d + "/out/frame_000004.obj"));
  EXPECT_FALSE(fs::exists(d + "/out/frame_000005.obj"));
  // from the apex on the controls hold, and every frame is the same equilibrium: no lag
  EXPECT_EQ(sh("compare " + d + "/out/frame_000002.obj " + d + "/out/frame_000004.obj --tol 1e-5").code, 0);
  EXPECT_EQ(sh("compare " + d + "/out/frame_000001.obj " + d + "/out/frame_000002.obj --tol 1e-2").code, 1);
  // the still settles from rest in 4 load steps, the clip warm from its last frame: the mouth corner
  // can end in a neighbouring equilibrium (docs/animation.md; 0.10 cm measured)
  ASSERT_EQ(sh("equilibrium --au 12 -o " + d + "/au12.obj").code, 0);
  EXPECT_EQ(sh("compare " + d + "/out/frame_000002.obj " + d + "/au12.obj --tol 0.15").code, 0);
  // the paper's dynamics lag the script: after the apex the tissue is still moving
  const Out dyn = sh("animate --script " + d + "/s.toml --no-render -o " + d + "/dyn/");
  ASSERT_EQ(dyn.code, 0) << dyn.output;
  EXPECT_EQ(sh("compare " + d + "/dyn/frame_000002.obj " + d + "/dyn/frame_000004.obj --tol 1e-2").code, 1);
}

// AU 45 given only its start is a 0.3 s blink: closing 0.1 s, closed 0.05 s, opening 0.15 s
TEST(AnimateCli, ABlinkClosesTheLidsAtItsApexAndOpensThemAgain) {
  const std::string d = dir("anim_blink");
  std::ofstream(d + "/s.toml") << "[script]\nduration = 0.8\n[[event]]\nau = 45\nstart = 0.2\n"
                                  "[[event]]\nau = 45\nstart = 0.6\napex = 0.7\n";
  physface::Timeline tl;
  ASSERT_TRUE(physface::load_timeline(d + "/s.toml", &tl).ok);
  ASSERT_EQ(tl.events.size(), 2u);
  EXPECT_NEAR(tl.events[0].apex, 0.3, 1e-12);
  EXPECT_NEAR(tl.events[0].release, 0.35, 1e-12);
  EXPECT_NEAR(tl.events[0].end, 0.5, 1e-12);
  EXPECT_LT(tl.events[1].release, 0.0);  // given its apex, an AU 45 event is an ordinary one: it holds
  const Out r = sh("animate --script " + d + "/s.toml --dynamics quasi-static --fps 20 --no-render -o " + d + "/out/");
  ASSERT_EQ(r.code, 0) << r.output;
  // the middle of the right eye's lid margins (159 over 145), mm, in frame f (t = f / 20 s)
  auto gap = [&](int f) {
    char name[64];
    std::snprintf(name, sizeof name, "/out/frame_%06d.obj", f);
    physface::TriMesh m;
    std::vector<std::string> warnings;
    EXPECT_TRUE(physface::read_mesh(d + name, &m, warnings).ok) << name;
    return 10 * (m.vertices(1, 159) - m.vertices(1, 145));
  };
  EXPECT_GT(gap(0), 6.0);   // open: 6.7 mm at rest
  EXPECT_LT(gap(6), 0.5);   // t = 0.30, the apex: closed
  EXPECT_LT(gap(7), 0.5);   // t = 0.35, still closed
  EXPECT_GT(gap(10), 6.0);  // t = 0.50: open again
  EXPECT_LT(gap(16), 0.5);  // the second event holds the lids closed to the end
}

TEST(DemoCli, WritesTheNineStillsAndTheContactSheet) {
  const std::string d = dir("demo");
  const Out r = sh("demo --size 160x160 -o " + d);
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* f : {"relaxed_oblique", "relaxed_frontal", "jaw_rotated", "happiness", "sadness", "surprise", "anger",
                        "fear", "disgust", "contact_sheet"})
    EXPECT_TRUE(fs::exists(d + "/" + f + ".png")) << f;
  EXPECT_NE(r.output.find("demo finished in"), std::string::npos);
}

}  // namespace
