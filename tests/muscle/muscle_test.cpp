// Muscles, jaw and FACS on the default face: directions of motion (shared docs/facs.md §3B),
// symmetry, linearity, order independence, and bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "physface/app/session.h"
#include "support/default_face.h"
#include "physface/facs/timeline.h"
#include "physface/io/muscle_io.h"
#include "physface/sim/forces.h"
#include "sim/forces_internal.h"

namespace physface {
namespace {

const World& face() { return test::default_face(); }

// landmark ids (MediaPipe numbering, subject's left = +x)
constexpr Index kCornerR = 61, kCornerL = 291, kInnerBrowR = 55, kInnerBrowL = 285, kOuterBrowR = 70, kOuterBrowL = 300;
constexpr Index kBrowMedialR = 107, kBrowMedialL = 336;  // medial ends of the upper brow contours
constexpr Index kUpperLip = 0, kLowerLipInner = 14, kUpperLipInner = 13, kChin = 152, kNoseWingR = 129, kNoseWingL = 358;

struct Displacement {
  Matrix3X d;  // surface displacement from rest
  Vec3 operator[](Index v) const { return d.col(v); }
};

Displacement settle_with(const ControlRequest& r) {
  return {test::settled_surface(face(), r) - face().model.surface.vertices};
}

// smallest V/V0 over a state's volume elements (below 0: one is inverted)
Real smallest_volume_ratio(const FaceModel& m, const SimState& s) {
  Real lowest = 1;
  for (const VolumeElement& e : m.volumes) lowest = std::min(lowest, element_volume(e, s.x.data()) / e.rest_volume);
  return lowest;
}

// RMS distance of a refined face's input vertices (ids kept) from the unrefined face's settled ones
Real rms_from_unrefined(const FaceModel& fine, const SimState& s, const Displacement& coarse) {
  Real sq = 0;
  for (Index v = 0; v < face().model.n_surface; ++v)
    sq += (s.x.col(v) - fine.node_rest.col(v) - coarse[v]).squaredNorm();
  return std::sqrt(sq / face().model.n_surface);
}

ControlRequest au(int id, Real intensity = 1.0) {
  ControlRequest r;
  r.aus.push_back({id, intensity});
  return r;
}
ControlRequest expression(const std::string& name, Real emphasis = 1.0) {
  ControlRequest r;
  r.expressions.push_back({name, emphasis});
  return r;
}
ControlRequest muscle(const std::string& name, Real c) {
  ControlRequest r;
  r.muscles.push_back({name, c});
  return r;
}

Real distance_x(const Displacement& d, Index a, Index b) {
  const auto& rest = face().model.surface.vertices;
  return std::abs((rest(0, a) + d[a].x()) - (rest(0, b) + d[b].x())) - std::abs(rest(0, a) - rest(0, b));
}

TEST(MuscleDirections, ZygomaticMajorRaisesTheCornersAndMovesThemApart) {
  const auto d = settle_with(au(12));
  EXPECT_GT(d[kCornerR].y(), 0.1);
  EXPECT_GT(d[kCornerL].y(), 0.1);
  EXPECT_GT(distance_x(d, kCornerR, kCornerL), 0.05);
}

TEST(MuscleDirections, AngularDepressorLowersTheCorners) {
  const auto d = settle_with(au(15));
  EXPECT_LT(d[kCornerR].y(), -0.05);
  EXPECT_LT(d[kCornerL].y(), -0.05);
}

TEST(MuscleDirections, FrontalisInnerRaisesTheInnerBrowMoreThanTheOuter) {
  const auto d = settle_with(au(1));
  EXPECT_GT(d[kInnerBrowR].y(), 0.1);
  EXPECT_GT(d[kInnerBrowL].y(), 0.1);
  EXPECT_GT(d[kInnerBrowL].y(), d[kOuterBrowL].y());
}

TEST(MuscleDirections, FrontalisOuterRaisesTheOuterBrowMoreThanTheInner) {
  const auto d = settle_with(au(2));
  EXPECT_GT(d[kOuterBrowL].y(), 0.05);
  EXPECT_GT(d[kOuterBrowL].y(), d[kInnerBrowL].y());
  EXPECT_GT(d[kOuterBrowR].y(), d[kInnerBrowR].y());
}

TEST(MuscleDirections, CorrugatorLowersTheBrowsAndDrawsThemTogether) {
  const auto d = settle_with(au(4));
  EXPECT_LT(d[kInnerBrowR].y(), -0.05);
  EXPECT_LT(d[kInnerBrowL].y(), -0.05);
  // drawn together at the brows' medial ends; the skin below them bulges (the paper's "bulging of
  // the inner portion of the brow at the root of the nose")
  EXPECT_LT(distance_x(d, kBrowMedialR, kBrowMedialL), -0.1);
  EXPECT_GT(d[kInnerBrowL].z(), 0.0);
}

TEST(MuscleDirections, LevatorsRaiseTheUpperLipAndTheNoseWing) {
  const auto d10 = settle_with(au(10));
  EXPECT_GT(d10[kUpperLip].y(), 0.0);
  const auto d9 = settle_with(au(9));
  EXPECT_GT(d9[kNoseWingR].y(), 0.05);
  EXPECT_GT(d9[kNoseWingL].y(), 0.05);
}

TEST(MuscleDirections, RisoriusPullsTheCornersLaterally) {
  const auto d = settle_with(au(20));
  EXPECT_GT(distance_x(d, kCornerR, kCornerL), 0.1);
}

TEST(MuscleDirections, DepressorLabiiLowersAndMentalisRaisesTheLowerLip) {
  EXPECT_LT(settle_with(au(16))[kLowerLipInner].y(), -0.05);
  EXPECT_GT(settle_with(au(17))[17].y(), 0.02);
}

TEST(MuscleDirections, OrbicularisOrisNarrowsTheMouth) {
  const auto d = settle_with(au(24));
  EXPECT_LT(distance_x(d, kCornerR, kCornerL), -0.05);
}

TEST(Jaw, RotationOpensTheLipsAndLowersTheChin) {
  ControlRequest r;
  r.jaw_deg = 12;
  const auto d = settle_with(r);
  EXPECT_LT(d[kChin].y(), -0.5);
  const Real gap = d[kUpperLipInner].y() - d[kLowerLipInner].y();
  EXPECT_GT(gap, 0.5);
}

TEST(Jaw, OpensTheRefinedFaceAsTheInputMeshAndKeepsEveryElementRightSideOut) {
  // a refined face's jaw region is the input's region and the vertices made on its edges, and its
  // rotation is the input's, interpolated: the chin drops as on the input mesh and no element
  // inverts up to 25 degrees (refine 1; see docs/scenes.md for finer levels)
  World fine;
  ASSERT_TRUE(load_world("face", {"scene.refine=1"}, &fine).ok);
  const auto& on = fine.model.surface_on_jaw;
  const auto& coarse_on = face().model.surface_on_jaw;
  EXPECT_GT(std::count(on.begin(), on.end(), 1), 3 * std::count(coarse_on.begin(), coarse_on.end(), 1));
  for (Index v = 0; v < face().model.n_surface; ++v) EXPECT_EQ(on[v], coarse_on[v]) << v;
  ControlRequest r;
  r.jaw_deg = 14;
  const auto coarse_d = settle_with(r);
  SettleResult res;
  ASSERT_TRUE(settle(fine, r, &res).ok);
  const Vec3 fine_chin = res.state.x.col(kChin) - fine.model.node_rest.col(kChin);
  EXPECT_LT(coarse_d[kChin].y(), -1.0);
  EXPECT_NEAR(fine_chin.y(), coarse_d[kChin].y(), 0.1 * std::abs(coarse_d[kChin].y()));
  EXPECT_EQ(first_inverted_element(fine.model, res.state), -1);
  r.jaw_deg = 25;
  ASSERT_TRUE(settle(fine, r, &res).ok);
  EXPECT_TRUE(res.summary.usable()) << res.summary.message;
  EXPECT_EQ(first_inverted_element(fine.model, res.state), -1);
}

// a refined face stands for the same tissue (docs/model.md, "Refined faces"): each expression
// settles with the input's 468 vertices within 9% of the unrefined face's largest motion (RMS) and
// no element below a quarter of its rest volume, and happiness and surprise with six landmarks
// within 0.15 cm. Measured at refine 1 with the textbook-strength muscles: RMS up to 0.100 cm
// (surprise) and up to 8.1% of the largest motion (anger: 0.074 of 0.92 cm); one expression per
// test, so none runs over a minute (6-16 s each).
class RefinedExpression : public ::testing::TestWithParam<std::string> {};

TEST_P(RefinedExpression, MovesTheRefinedFaceAsTheInputMeshWithNoElementNearlyFlat) {
  static World* fine = [] {
    auto* w = new World;
    EXPECT_TRUE(load_world("face", {"scene.refine=1"}, w).ok);
    return w;
  }();
  const std::string name = GetParam();
  const auto coarse = settle_with(expression(name));
  SettleResult res;
  ASSERT_TRUE(settle(*fine, expression(name), &res).ok);
  ASSERT_EQ(res.summary.termination, Termination::converged) << res.summary.message;
  if (name == "happiness" || name == "surprise")
    for (Index v : {kCornerR, kCornerL, kInnerBrowR, kUpperLip, kLowerLipInner, kChin}) {
      const Vec3 d = res.state.x.col(v) - fine->model.node_rest.col(v);
      EXPECT_LT((d - coarse[v]).norm(), 0.15) << v;
    }
  const Real largest = coarse.d.colwise().norm().maxCoeff();
  const Real rms = rms_from_unrefined(fine->model, res.state, coarse);
  EXPECT_LT(rms, 0.09 * largest) << "RMS " << rms << " cm, largest motion " << largest << " cm";
  EXPECT_GT(smallest_volume_ratio(fine->model, res.state), 0.25);
}

INSTANTIATE_TEST_SUITE_P(AllSix, RefinedExpression,
                         ::testing::Values("happiness", "surprise", "sadness", "anger", "fear", "disgust"));

TEST(SlowExpressions, SadnessSettlesOnTheTwiceRefinedFaceWithEveryElementRightSideOut) {
  // refine 2 (27,264 elements; dt 0.02 / 16): before its skin and volume terms followed the
  // refinement, sadness settled with an inverted element (and happiness and anger diverged).
  // The dynamic settle took 3-8 minutes, the default static solve 79-106 s. Solved to a residual of
  // 1e-4 (still 5x below the dynamic settle's tolerance) in 2 load steps it takes about 31 s; it
  // stays under `./scripts/test --slow`, since a loaded CI machine can double that
  World fine;
  ASSERT_TRUE(load_world("face", {"scene.refine=2", "sim.threads=2", "equilibrium.static_tol_force=1e-4",
                                  "equilibrium.load_steps=2"}, &fine).ok);
  EXPECT_DOUBLE_EQ(fine.scene.sim.dt, 0.02 / 16);
  const auto coarse = settle_with(expression("sadness"));
  SettleResult res;
  ASSERT_TRUE(settle(fine, expression("sadness"), &res).ok);
  ASSERT_EQ(res.summary.termination, Termination::converged) << res.summary.message;
  EXPECT_GT(smallest_volume_ratio(fine.model, res.state), 0.25);
  EXPECT_LT(rms_from_unrefined(fine.model, res.state, coarse), 0.09 * coarse.d.colwise().norm().maxCoeff());
}

TEST(Settle, ReportsProgressAfterEachCheckAndPrintsItWhenAsked) {
  // long dynamic settles (refined faces take minutes) report their progress: the callback sees every
  // check in order, the last one with the residual the summary ends on
  std::vector<Real> times;
  Residual last;
  SettleResult res;
  ASSERT_TRUE(settle(test::dynamic_face(), expression("happiness"), &res, [&](const SimState& s, const Residual& r) {
                times.push_back(s.t);
                last = r;
              }).ok);
  ASSERT_TRUE(res.summary.usable());
  ASSERT_GT(times.size(), 10u);
  EXPECT_TRUE(std::is_sorted(times.begin(), times.end()));
  EXPECT_DOUBLE_EQ(times.back(), res.state.t);
  EXPECT_EQ(last.max_speed, res.summary.final_residual.max_speed);
  // the printed form (every 0 s here; the commands print every 10 s)
  std::ostringstream out;
  ASSERT_TRUE(settle(test::dynamic_face(), expression("happiness"), &res, progress_every(0.0, out, test::dynamic_face())).ok);
  const std::string text = out.str();
  EXPECT_EQ(static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n')), times.size()) << text.substr(0, 400);
  EXPECT_NE(text.find("settling scene 'face': t = "), std::string::npos) << text.substr(0, 400);
  EXPECT_NE(text.find("(tol_speed 0.002)"), std::string::npos) << text.substr(0, 400);
}

TEST(Settle, AStaticSolveReportsItsProgressToo) {
  // a refined static solve runs for minutes: it prints its load step, iterations and residual
  std::ostringstream out;
  SettleResult res;
  ASSERT_TRUE(settle(face(), expression("happiness"), &res, {}, static_progress_every(0.0, out, face())).ok);
  ASSERT_TRUE(res.summary.usable());
  const std::string text = out.str();
  EXPECT_NE(text.find("physface: solving scene 'face': load step 1/4, 10 static iterations, largest force "),
            std::string::npos) << text.substr(0, 400);
  EXPECT_NE(text.find("load step 4/4"), std::string::npos);
  EXPECT_NE(text.find("(tolerance 1e-06)"), std::string::npos);
}

TEST(Expressions, SettleToTheSameFaceOnEveryKernelInstructionSet) {
  // the face goldens (tests/golden, compared at 1e-6) must hold on a CPU without AVX-512: the
  // AVX2 and scalar kernels round differently, and the settled faces differ only by round-off
  // (measured 4-8e-15 cm; nudging the rest state by 1e-12 moved them 8e-15 to 1.1e-13). A slower
  // ramp is another matter: docs/model.md, "Equilibria and the path"
  using detail::ForceIsa;
  const ForceIsa best = detail::best_force_isa();
  for (const char* name : {"happiness", "sadness", "surprise", "anger", "fear", "disgust"}) {
    SCOPED_TRACE(name);
    const Displacement ref = settle_with(expression(name));
    for (ForceIsa isa : {ForceIsa::scalar, ForceIsa::avx2}) {
      if (static_cast<int>(isa) >= static_cast<int>(best)) continue;
      ASSERT_EQ(detail::set_force_isa(isa), isa);
      const Displacement d = settle_with(expression(name));
      detail::set_force_isa(best);
      EXPECT_LT((d.d - ref.d).colwise().norm().maxCoeff(), 1e-9) << detail::force_isa_name(isa);
    }
  }
}

TEST(Expressions, EachProducesItsPrototypesMotions) {
  const auto happy = settle_with(expression("happiness"));
  EXPECT_GT(happy[kCornerR].y(), 0.1);
  EXPECT_GT(distance_x(happy, kCornerR, kCornerL), 0.0);
  const auto sad = settle_with(expression("sadness"));
  EXPECT_GT(sad[kInnerBrowL].y(), 0.1);
  EXPECT_LT(sad[kCornerL].y(), -0.05);
  const auto surprise = settle_with(expression("surprise"));
  for (Index v : {kInnerBrowR, kInnerBrowL, kOuterBrowR, kOuterBrowL}) EXPECT_GT(surprise[v].y(), 0.0) << v;
  EXPECT_GT(surprise[kUpperLipInner].y() - surprise[kLowerLipInner].y(), 0.3);
  const auto fear = settle_with(expression("fear"));
  EXPECT_GT(fear[kInnerBrowL].y(), 0.1);
  EXPECT_GT(fear[kUpperLipInner].y() - fear[kLowerLipInner].y(), 0.1);
  const auto anger = settle_with(expression("anger"));
  EXPECT_LT(anger[kInnerBrowL].y(), -0.05);
  EXPECT_LT(distance_x(anger, kBrowMedialR, kBrowMedialL), -0.05);
  const auto disgust = settle_with(expression("disgust"));
  EXPECT_GT(disgust[kNoseWingL].y(), 0.05);
  EXPECT_LT(disgust[kCornerL].y(), 0.0);
}

// mirror partner of every surface vertex (x -> -x)
std::vector<Index> mirror_map() {
  const auto& v = face().model.surface.vertices;
  std::vector<Index> m(v.cols(), -1);
  for (Index i = 0; i < v.cols(); ++i) {
    Vec3 p = v.col(i);
    p.x() = -p.x();
    Real best = 1e9;
    for (Index j = 0; j < v.cols(); ++j) {
      const Real d = (v.col(j) - p).norm();
      if (d < best) { best = d; m[i] = j; }
    }
  }
  return m;
}

TEST(Symmetry, SymmetricExpressionsGiveMirrorSymmetricEquilibria) {
  const auto mirror = mirror_map();
  for (const char* e : {"happiness", "surprise", "anger"}) {
    const auto d = settle_with(expression(e));
    Real worst = 0;
    for (Index i = 0; i < d.d.cols(); ++i) {
      Vec3 m = d[mirror[i]];
      m.x() = -m.x();
      worst = std::max(worst, (d[i] - m).norm());
    }
    // tolerance: 1e-3 cm, the size of the equilibrium tolerance's effect
    EXPECT_LT(worst, 1e-3) << e;
  }
}

TEST(Symmetry, AnAsymmetricContractionMovesOneSide) {
  const auto d = settle_with(muscle("zygomatic_major_left", 0.8));
  EXPECT_GT(d[kCornerL].y(), 0.1);
  EXPECT_LT(std::abs(d[kCornerR].y()), 0.3 * d[kCornerL].y());
}

TEST(Linearity, ZeroContractionLeavesTheRestMeshAndMotionGrowsWithContraction) {
  EXPECT_LT(settle_with(muscle("zygomatic_major_left", 0.0)).d.cwiseAbs().maxCoeff(), 1e-12);
  Real last = 0;
  for (Real c : {0.1, 0.2, 0.4, 0.7, 1.0}) {
    const Real m = settle_with(muscle("zygomatic_major_left", c))[kCornerL].norm();
    EXPECT_GT(m, last) << c;
    last = m;
  }
}

TEST(OrderIndependence, ShufflingTheMuscleSetGivesTheSameEquilibrium) {
  const World& w = face();
  MuscleSetSpec spec;
  ASSERT_TRUE(load_muscle_set(w.scene.muscles_path, w.model, &spec).ok);
  std::mt19937 rng(7);
  std::shuffle(spec.muscles.begin(), spec.muscles.end(), rng);
  World shuffled;
  ASSERT_TRUE(load_world("face", {}, &shuffled).ok);
  ASSERT_TRUE(attach_muscles(spec, shuffled.model, shuffled.rig).ok);
  ASSERT_TRUE(load_facs_table(w.scene.facs_path, shuffled.rig, &shuffled.facs).ok);
  SettleResult a, b;
  ASSERT_TRUE(settle(w, expression("happiness"), &a).ok);
  ASSERT_TRUE(settle(shuffled, expression("happiness"), &b).ok);
  EXPECT_LT((a.state.x - b.state.x).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Controls, UnknownNamesAndOutOfRangeValuesAreErrorsListingTheValidOnes) {
  Controls c;
  const World& w = face();
  Status s = resolve_controls(w.rig, w.facs, muscle("zygomatic_major_middle", 0.5), &c);
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.message.find("zygomatic_major_left"), std::string::npos) << s.message;
  s = resolve_controls(w.rig, w.facs, expression("boredom"), &c);
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.message.find("happiness"), std::string::npos) << s.message;
  s = resolve_controls(w.rig, w.facs, au(28), &c);
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.message.find("no actuator"), std::string::npos) << s.message;
  EXPECT_FALSE(resolve_controls(w.rig, w.facs, muscle("zygomatic_major_left", 1.5), &c).ok);
  ControlRequest jaw;
  jaw.jaw_deg = 90;
  EXPECT_FALSE(resolve_controls(w.rig, w.facs, jaw, &c).ok);
  ControlRequest::Muscle m;
  EXPECT_FALSE(parse_muscle_arg("zygomatic_major_left=-0.1", &m).ok);
  ControlRequest::Expr e;
  EXPECT_FALSE(parse_expression_arg("happiness:3", &e).ok);
  EXPECT_TRUE(parse_expression_arg("happiness:1.5", &e).ok);
}

std::string write_tmp(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() / "physface_muscle_test";
  std::filesystem::create_directories(dir);
  const std::string p = (dir / name).string();
  std::ofstream(p) << text;
  return p;
}

TEST(Controls, ContributionsSumAndSaturateAtFullContractionAndTheJawAtItsRange) {
  const World& w = face();
  const Index z = w.rig.find("zygomatic_major_left"), zr = w.rig.find("zygomatic_major_right");
  Controls c;
  // AU 12 at 1: its weight 0.5
  ASSERT_TRUE(resolve_controls(w.rig, w.facs, au(12, 1.0), &c).ok);
  EXPECT_DOUBLE_EQ(c.contraction[z], 0.5);
  // plus a direct 0.3 on one side: the sum, on that side only
  ControlRequest r = au(12, 1.0);
  r.muscles.push_back({"zygomatic_major_left", 0.3});
  ASSERT_TRUE(resolve_controls(w.rig, w.facs, r, &c).ok);
  EXPECT_DOUBLE_EQ(c.contraction[z], 0.8);
  EXPECT_DOUBLE_EQ(c.contraction[zr], 0.5);
  // plus 0.7 more: 1.5 saturates at 1
  r.muscles.push_back({"zygomatic_major_left", 0.7});
  ASSERT_TRUE(resolve_controls(w.rig, w.facs, r, &c).ok);
  EXPECT_DOUBLE_EQ(c.contraction[z], 1.0);
  EXPECT_DOUBLE_EQ(c.contraction[zr], 0.5);
  // happiness at emphasis 2 takes AU 12 at 2: exactly full
  ASSERT_TRUE(resolve_controls(w.rig, w.facs, expression("happiness", 2.0), &c).ok);
  EXPECT_DOUBLE_EQ(c.contraction[z], 1.0);
  // the jaw: AU 26 (12 deg) + AU 27 (22 deg) = 34 deg, held at the range's 25
  ControlRequest jaw = au(26, 1.0);
  jaw.aus.push_back({27, 1.0});
  ASSERT_TRUE(resolve_controls(w.rig, w.facs, jaw, &c).ok);
  EXPECT_DOUBLE_EQ(c.jaw_deg, w.rig.jaw.max_deg);
  ASSERT_TRUE(resolve_controls(w.rig, w.facs, au(26, 0.5), &c).ok);
  EXPECT_DOUBLE_EQ(c.jaw_deg, 6.0);
}

TEST(Timeline, AtBlendsEachEventByItsEnvelope) {
  Timeline tl;
  tl.duration = 4;
  TimelineEvent smile;  // rises linearly over [0, 1], holds, falls over [2, 3]
  smile.request.muscles.push_back({"zygomatic_major_left", 0.8});
  smile.start = 0, smile.apex = 1, smile.release = 2, smile.end = 3;
  smile.interpolation = Interpolation::linear;
  TimelineEvent jaw;  // a step at 0.5, held to the end
  jaw.request.jaw_deg = 10.0;
  jaw.start = 0.5, jaw.apex = 0.5;
  TimelineEvent brow;  // smoothstep over [0, 1]
  brow.request.aus.push_back({1, 2.0});
  brow.start = 0, brow.apex = 1;
  tl.events = {smile, jaw, brow};
  auto muscle_value = [](const ControlRequest& r) { return r.muscles.empty() ? 0.0 : r.muscles[0].value; };
  const ControlRequest at0 = tl.at(0.25);
  EXPECT_DOUBLE_EQ(muscle_value(at0), 0.8 * 0.25);
  EXPECT_FALSE(at0.jaw_deg.has_value());
  ASSERT_EQ(at0.aus.size(), 1u);
  EXPECT_DOUBLE_EQ(at0.aus[0].intensity, 2.0 * (0.25 * 0.25 * (3 - 2 * 0.25)));
  const ControlRequest mid = tl.at(1.5);
  EXPECT_DOUBLE_EQ(muscle_value(mid), 0.8);
  EXPECT_DOUBLE_EQ(*mid.jaw_deg, 10.0);
  EXPECT_DOUBLE_EQ(mid.aus[0].intensity, 2.0);
  EXPECT_DOUBLE_EQ(muscle_value(tl.at(2.75)), 0.8 * 0.25);
  const ControlRequest late = tl.at(3.5);
  EXPECT_TRUE(late.muscles.empty());  // the smile is over
  EXPECT_DOUBLE_EQ(*late.jaw_deg, 10.0);
}

TEST(MuscleFiles, MalformedSetsNameTheMuscleFileAndLine) {
  const FaceModel& m = face().model;
  MuscleSetSpec spec;
  FaceModel copy = m;
  MuscleRig rig;
  // zero length
  ASSERT_TRUE(load_muscle_set(write_tmp("zero.toml", "[[muscle]]\nname = \"bad\"\nattachment_vertex = 4\nemergence_vertex = 4\n"
                                                     "emergence_offset = [0.0, 0.0, 0.0]\n"), m, &spec).ok);
  spec.muscles[0].emergence = spec.muscles[0].attachment;
  Status s = attach_muscles(spec, copy, rig);
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.message.find("'bad'"), std::string::npos) << s.message;
  EXPECT_NE(s.message.find("zero length"), std::string::npos) << s.message;
  // a zone touching nothing
  ASSERT_TRUE(load_muscle_set(write_tmp("far.toml", "[[muscle]]\nname = \"far\"\nattachment = [100.0, 0.0, 0.0]\n"
                                                    "emergence = [90.0, 0.0, 0.0]\nradius = 1.0\n"), m, &spec).ok);
  s = attach_muscles(spec, copy, rig);
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.message.find("touches no node"), std::string::npos) << s.message;
  EXPECT_NE(s.message.find("far.toml:1"), std::string::npos) << s.message;
  // unknown landmark and unknown key
  s = load_muscle_set(write_tmp("lm.toml", "[[muscle]]\nname = \"x\"\nattachment_vertex = 9999\nemergence = [0.0, 0.0, 0.0]\n"), m, &spec);
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.message.find("lm.toml:3"), std::string::npos) << s.message;
  s = load_muscle_set(write_tmp("key.toml", "[[muscle]]\nname = \"x\"\nattachment_vertex = 4\nemergence = [0.0, 0.0, 0.0]\nradus = 2.0\n"), m, &spec);
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.message.find("radus: unknown key"), std::string::npos) << s.message;
}

TEST(MuscleFiles, AnEyesTableNamesItsFaults) {
  const FaceModel& m = face().model;
  MuscleSetSpec spec;
  const std::string ring = "[33, 246, 161, 160, 159, 158, 157, 173, 133, 155, 154, 153, 145, 144, 163, 7]";
  struct Case {
    std::string text, says;
  };
  const Case cases[] = {
      {"[eyes]\nleft_ring = " + ring + "\n", "needs 'right_ring'"},
      {"[eyes]\nright_ring = [1, 2]\nleft_ring = " + ring + "\n", "needs at least 3 vertex ids"},
      {"[eyes]\nright_ring = [1, 2, 9999]\nleft_ring = " + ring + "\n", "vertex 9999 is outside the mesh"},
      {"[eyes]\nright_ring = " + ring + "\nleft_ring = " + ring + "\ncontact_stiffness = -1.0\n", "contact_stiffness"},
      {"[eyes]\nright_ring = " + ring + "\nleft_ring = " + ring + "\ncontact_stifness = 4.0\n", "unknown key"},
  };
  for (const Case& c : cases) {
    const Status s = load_muscle_set(write_tmp("eyes.toml", c.text), m, &spec);
    EXPECT_FALSE(s.ok) << c.text;
    EXPECT_NE(s.message.find(c.says), std::string::npos) << s.message;
    EXPECT_NE(s.message.find("eyes.toml:"), std::string::npos) << s.message;
    EXPECT_EQ(s.message.find('\n'), std::string::npos) << s.message;
  }
  // a ring whose eyeball would hold a rest vertex: the fit places the ball behind every vertex, so a
  // valid file always attaches; the contact of a hand-placed ball that does is refused
  ASSERT_TRUE(load_muscle_set(write_tmp("eyes.toml", "[eyes]\nright_ring = " + ring + "\nleft_ring = " + ring + "\n"), m, &spec).ok);
  FaceModel copy = m;
  MuscleRig rig;
  ASSERT_TRUE(attach_muscles(spec, copy, rig).ok);
  EyeFit fit = copy.eyes;
  fit.eye[0].centre = copy.node_rest.col(159);
  const Status s = attach_eye_contact(fit, spec.eyes.right_ring, spec.eyes.left_ring, 40.0, copy);
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.message.find("inside the right eyeball at rest"), std::string::npos) << s.message;
}

}  // namespace
}  // namespace physface
