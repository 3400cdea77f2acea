// The model's side of the analysis: L-BFGS static equilibria, make-up, projection, the painted
// renderer, synthetic frames and the feature response table.
#include "app/analysis_model.h"
#include "app/face_view.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "physface/render/face_decor.h"
#include "physface/sim/forces.h"
#include "physface/sim/static_solve.h"

namespace physface {

// ---------------------------------------------------------------- static equilibrium (L-BFGS)

StaticSettleSummary settle_static(const World& w, const Controls& controls, SimState* state, Real tol_force,
                                  int max_iterations) {
  apply_controls(w.model, w.rig, controls, *state);
  StaticOptions options;
  options.tol_force = tol_force;
  options.max_iterations = max_iterations;
  SimScratch scratch = make_scratch(w.model);
  const StaticSummary s = solve_static_lbfgs(w.model, options, *state, scratch);
  StaticSettleSummary r;
  r.converged = s.converged();
  r.iterations = s.iterations;
  r.evaluations = s.energy_evaluations;
  r.max_force = s.max_force;
  r.seconds = s.seconds;
  return r;
}

// ---------------------------------------------------------------- view and make-up

AnalysisView default_analysis_view(const World& w, int width, int height) {
  AnalysisView v;
  Vec3 centre;
  Real size = 1;
  bounding_centre_and_size(w.model.surface.vertices, &centre, &size);
  Status s;
  v.camera = camera_preset("frontal", centre, size, &s);
  v.width = width;
  v.height = height;
  return v;
}

Matrix2X project_points(const AnalysisView& v, const Matrix3X& p) {
  Matrix2X out(2, p.cols());
  for (Index i = 0; i < p.cols(); ++i)
    out.col(i) = project_to_pixel(v.camera, v.width, v.height, p.col(i)) - Eigen::Vector2d(0.5, 0.5);
  return out;
}

Eigen::Vector2d head_centre(const World& w, const AnalysisView& v) {
  Vec3 centre;
  Real size = 1;
  bounding_centre_and_size(w.model.surface.vertices, &centre, &size);
  Matrix3X c(3, 1);
  c.col(0) = centre;
  return project_points(v, c).col(0);
}

Status make_makeup(const World& w, Makeup* out) {
  if (w.scene.kind != SceneKind::face || w.model.n_surface != 468 || w.scene.refine != 0)
    return Status::error("the analysis needs the default face (the 468-vertex MediaPipe mesh without refinement); scene '" +
                         w.scene.name + "' has " + std::to_string(w.model.n_surface) + " surface vertices");
  out->regions = mediapipe_makeup_regions();
  if (Status s = makeup_outlines(w.model.surface.triangles, w.model.n_surface, out->regions, &out->outlines); !s) return s;
  const Vec3 skin = default_render_options().skin.diffuse;
  return paint_surface(w.model.surface.triangles, w.model.n_surface, out->regions, skin, &out->painted);
}

std::vector<FeatureContour> project_outlines(const World& w, const Makeup& mk, const AnalysisView& v, const SimState& s) {
  const Matrix3X x = surface_positions(w.model, s);
  std::vector<FeatureContour> out;
  for (const RegionOutline& o : mk.outlines) {
    FeatureContour c;
    c.name = o.name;
    c.closed = o.closed;
    c.points = project_points(v, outline_positions(o, x));
    out.push_back(std::move(c));
  }
  return out;
}

// ---------------------------------------------------------------- rendering

AnalysisRenderer::AnalysisRenderer(const World& w, const Makeup* mk, const AnalysisView& v, int supersample)
    : world_(w), makeup_(mk), view_(v) {
  options_ = default_render_options();
  options_.supersample = supersample;
  has_decor_ = default_face_decor(w, &decor_);
  Status s;
  renderer_ = Renderer::create("osmesa", &s);
  if (!renderer_) throw UsageError{"cannot start off-screen rendering: " + s.message};
}

Status AnalysisRenderer::draw(const SimState& state, const Controls& controls, bool painted, int scale, Image* out) {
  const FaceModel& m = world_.model;
  positions_ = state.x.leftCols(m.n_surface);
  RenderScene scene;
  scene.camera = view_.camera;
  if (has_decor_) {
    scene.decor = decor_;
    scene.decor.jaw_angle_deg = controls.jaw_deg;
  }
  if (painted && makeup_) {
    painted_positions(makeup_->painted, positions_, &painted_positions_);
    scene.surfaces.push_back(SurfaceLayer{&painted_positions_, &makeup_->painted.triangles, &makeup_->painted.colours,
                                          std::nullopt, has_decor_});
  } else {
    scene.surfaces.push_back(SurfaceLayer{&positions_, &m.surface.triangles, nullptr, std::nullopt, has_decor_});
  }
  RenderOptions o = options_;
  o.width = view_.width * scale;
  o.height = view_.height * scale;
  return renderer_->render(scene, o, out);
}

Status render_synthetic_frame(AnalysisRenderer& r, const AnalysisView& v, const SimState& state, const Controls& controls,
                              const HeadPose& pose, const Eigen::Vector2d& centre, Real blur_sigma, Real noise_sigma,
                              unsigned seed, cv::Mat* grey, bool painted) {
  Image big;
  if (Status s = r.draw(state, controls, painted, 2, &big); !s) return s;
  cv::Mat rgb(big.height, big.width, CV_8UC3, big.rgb.data());
  cv::Mat moved;
  if (pose.tx != 0 || pose.ty != 0 || pose.roll_deg != 0) {
    // the pose in final-image pixel indices maps to the 2x image as: same rotation, centre 2c + 1/2, translation 2t
    const Real a = pose.roll_deg * 3.14159265358979323846 / 180.0;
    const Eigen::Vector2d c2 = 2 * centre + Eigen::Vector2d(0.5, 0.5);
    Eigen::Matrix2d R;
    R << std::cos(a), std::sin(a), -std::sin(a), std::cos(a);
    const Eigen::Vector2d off = c2 + 2 * Eigen::Vector2d(pose.tx, pose.ty) - R * c2;
    cv::Mat M = (cv::Mat_<double>(2, 3) << R(0, 0), R(0, 1), off.x(), R(1, 0), R(1, 1), off.y());
    const Vec3 bg = default_render_options().background * 255.0;
    cv::warpAffine(rgb, moved, M, rgb.size(), cv::INTER_CUBIC, cv::BORDER_CONSTANT, cv::Scalar(bg.x(), bg.y(), bg.z()));
  } else {
    moved = rgb;
  }
  cv::Mat small;
  cv::resize(moved, small, cv::Size(v.width, v.height), 0, 0, cv::INTER_AREA);
  cv::cvtColor(small, *grey, cv::COLOR_RGB2GRAY);
  degrade_image(grey, blur_sigma, noise_sigma, seed);
  return Status::success();
}

// ---------------------------------------------------------------- response table

std::vector<EstimatorParameter> estimator_parameters(const World& w) {
  std::vector<EstimatorParameter> p;
  for (const std::string& name : w.rig.names) p.push_back({name, 0.0, 1.0, false});
  if (w.rig.jaw.enabled) p.push_back({"jaw_deg", w.rig.jaw.min_deg, w.rig.jaw.max_deg, true});
  return p;
}

namespace {

// fixed arc-length samples along a polyline: (segment start index, fraction) per sample
void arc_samples(const Matrix2X& poly, bool closed, Real spacing, std::vector<Index>* seg, std::vector<Real>* frac) {
  const Index n = poly.cols();
  const Index segs = closed ? n : n - 1;
  Real total = 0;
  std::vector<Real> len(static_cast<std::size_t>(segs));
  for (Index i = 0; i < segs; ++i) {
    len[static_cast<std::size_t>(i)] = (poly.col((i + 1) % n) - poly.col(i)).norm();
    total += len[static_cast<std::size_t>(i)];
  }
  const Index count = std::max<Index>(closed ? 3 : 2, static_cast<Index>(std::lround(total / spacing)));
  const Real step = total / static_cast<Real>(closed ? count : count - 1);
  Index i = 0;
  Real start = 0;
  for (Index k = 0; k < count; ++k) {
    const Real at = std::min(k * step, total);
    while (i < segs - 1 && start + len[static_cast<std::size_t>(i)] < at) {
      start += len[static_cast<std::size_t>(i)];
      ++i;
    }
    const Real l = len[static_cast<std::size_t>(i)];
    seg->push_back(i);
    frac->push_back(l > 0 ? std::clamp((at - start) / l, 0.0, 1.0) : 0.0);
  }
}

Matrix2X apply_samples(const std::vector<Index>& seg, const std::vector<Real>& frac, const Matrix2X& poly) {
  const Index n = poly.cols();
  Matrix2X out(2, static_cast<Index>(seg.size()));
  for (std::size_t k = 0; k < seg.size(); ++k) {
    const Index i = seg[k];
    out.col(static_cast<Index>(k)) = (1 - frac[k]) * poly.col(i) + frac[k] * poly.col((i + 1) % n);
  }
  return out;
}

}  // namespace

ResponseSampling response_sampling(const World& w, const Makeup& mk, const AnalysisView& v, Real spacing) {
  ResponseSampling s;
  const SimState rest = make_rest_state(w.model);
  for (const FeatureContour& c : project_outlines(w, mk, v, rest)) {
    s.segment.emplace_back();
    s.fraction.emplace_back();
    arc_samples(c.points, c.closed, spacing, &s.segment.back(), &s.fraction.back());
  }
  return s;
}

Matrix2X sample_polyline(const ResponseSampling& sampling, std::size_t k, const Matrix2X& points) {
  return apply_samples(sampling.segment.at(k), sampling.fraction.at(k), points);
}

std::vector<Matrix2X> sampled_outlines(const World& w, const Makeup& mk, const AnalysisView& v,
                                       const ResponseSampling& sampling, const SimState& state) {
  std::vector<Matrix2X> out;
  const std::vector<FeatureContour> o = project_outlines(w, mk, v, state);
  for (std::size_t k = 0; k < o.size() && k < sampling.segment.size(); ++k)
    out.push_back(apply_samples(sampling.segment[k], sampling.fraction[k], o[k].points));
  return out;
}

Status build_feature_response(const World& w, const Makeup& mk, const AnalysisView& v, const ResponseSampling& sampling,
                              FeatureResponse* out, const std::function<void(int, int)>& progress) {
  FeatureResponse r;
  r.params = estimator_parameters(w);
  r.width = v.width;
  r.height = v.height;
  r.head_centre = head_centre(w, v);
  const std::size_t P = r.params.size();
  SimState rest = make_rest_state(w.model);
  Controls zero;
  zero.contraction.assign(static_cast<std::size_t>(w.rig.n_muscles()), 0.0);
  const StaticSettleSummary s0 = settle_static(w, zero, &rest);
  if (!s0.converged) return Status::error("the relaxed face did not settle (residual force " + std::to_string(s0.max_force) + ")");
  const std::vector<Matrix2X> rest_points = sampled_outlines(w, mk, v, sampling, rest);
  for (std::size_t k = 0; k < rest_points.size(); ++k) {
    ResponseContour rc;
    rc.name = mk.outlines[k].name;
    rc.closed = mk.outlines[k].closed;
    rc.rest = rest_points[k];
    rc.linear.resize(P);
    rc.quadratic.resize(P);
    r.contours.push_back(std::move(rc));
  }
  const int total = static_cast<int>(2 * P);
  int done = 0;
  for (std::size_t p = 0; p < P; ++p) {
    const EstimatorParameter& par = r.params[p];
    const Real c1 = par.is_jaw ? 8.0 : 0.5 * par.upper;
    const Real c2 = par.is_jaw ? 16.0 : par.upper;
    SimState s = rest;
    std::vector<Matrix2X> level[2];
    for (int l = 0; l < 2; ++l) {
      Controls c = zero;
      if (par.is_jaw) c.jaw_deg = l == 0 ? c1 : c2;
      else c.contraction[p] = l == 0 ? c1 : c2;
      const StaticSettleSummary ss = settle_static(w, c, &s);
      if (!ss.converged)
        return Status::error("the model did not settle with " + par.name + " at " + std::to_string(l == 0 ? c1 : c2) +
                             " (residual force " + std::to_string(ss.max_force) + ")");
      level[l] = sampled_outlines(w, mk, v, sampling, s);
      ++done;
      if (progress) progress(done, total);
    }
    for (std::size_t k = 0; k < r.contours.size(); ++k)
      fit_quadratic_response(r.contours[k].rest, level[0][k], level[1][k], c1, c2, &r.contours[k].linear[p],
                             &r.contours[k].quadratic[p]);
  }
  *out = std::move(r);
  return Status::success();
}

ModelRefiner::ModelRefiner(const World& w, const Makeup& mk, const AnalysisView& v, const ResponseSampling& sampling,
                           const RefineOptions& options)
    : world_(w), makeup_(mk), view_(v), sampling_(sampling), options_(options), params_(estimator_parameters(w)) {
  state_ = make_rest_state(w.model);
  jacobian_.resize(params_.size());
}

Controls ModelRefiner::controls_of(const std::vector<Real>& values) const {
  Controls c;
  c.contraction.assign(static_cast<std::size_t>(world_.rig.n_muscles()), 0.0);
  for (std::size_t p = 0; p < params_.size() && p < values.size(); ++p) {
    if (params_[p].is_jaw) c.jaw_deg = values[p];
    else c.contraction[p] = std::clamp(values[p], 0.0, 1.0);
  }
  return c;
}

ContractionEstimate ModelRefiner::refine(const std::function<ContractionEstimate(const LocalModel&)>& solve,
                                         const ContractionEstimate& initial) {
  ContractionEstimate e = initial;
  if (!e.status) return e;
  const std::size_t P = params_.size();
  for (int it = 0; it < options_.iterations; ++it) {
    LocalModel lm;
    lm.x_ref = e.values;
    settle_static(world_, controls_of(lm.x_ref), &state_, options_.settle_tolerance);
    ++settles_;
    lm.base = sampled_outlines(world_, makeup_, view_, sampling_, state_);
    // finite differences for the active parameters, reused while the estimate stays close
    bool stale = options_.finite_differences && x_jacobian_.size() != P;
    for (std::size_t p = 0; p < P && !stale && options_.finite_differences; ++p) {
      const Real range = params_[p].upper - params_[p].lower;
      const bool active = lm.x_ref[p] - params_[p].lower > options_.active * range;
      if (active != !jacobian_[p].empty() || std::abs(lm.x_ref[p] - x_jacobian_[p]) > options_.refresh * range) stale = true;
    }
    if (stale) {
      const std::vector<Matrix2X> base = lm.base;
      for (std::size_t p = 0; p < P; ++p) {
        jacobian_[p].clear();
        const Real range = params_[p].upper - params_[p].lower;
        if (!(lm.x_ref[p] - params_[p].lower > options_.active * range)) continue;
        std::vector<Real> xp = lm.x_ref;
        Real h = params_[p].is_jaw ? 1.0 : options_.step * range;
        if (xp[p] + h > params_[p].upper) h = -h;
        xp[p] += h;
        SimState s = state_;
        settle_static(world_, controls_of(xp), &s);
        ++settles_;
        const std::vector<Matrix2X> f = sampled_outlines(world_, makeup_, view_, sampling_, s);
        for (std::size_t k = 0; k < f.size(); ++k) jacobian_[p].push_back((f[k] - base[k]) / h);
      }
      x_jacobian_ = lm.x_ref;
    }
    if (options_.finite_differences) lm.jacobian = jacobian_;
    else lm.jacobian.assign(P, {});
    const ContractionEstimate next = solve(lm);
    if (!next.status) break;
    e = next;
  }
  return e;
}

std::vector<std::pair<Index, Index>> overlapping_pairs(const FeatureResponse& r, Real min_overlap,
                                                       const std::vector<Index>& among) {
  const std::size_t P = r.params.size();
  std::vector<Eigen::VectorXd> mag(P);
  for (std::size_t p = 0; p < P; ++p) {
    std::vector<Real> v;
    const Real u = r.params[p].upper;
    for (const ResponseContour& c : r.contours)
      for (Index j = 0; j < c.rest.cols(); ++j) v.push_back((c.linear[p].col(j) * u + c.quadratic[p].col(j) * u * u).norm());
    mag[p] = Eigen::Map<Eigen::VectorXd>(v.data(), static_cast<Index>(v.size()));
  }
  std::vector<std::pair<Index, Index>> out;
  auto wanted = [&](Index p) { return among.empty() || std::find(among.begin(), among.end(), p) != among.end(); };
  for (std::size_t p = 0; p < P; ++p)
    for (std::size_t q = p + 1; q < P; ++q) {
      if (!wanted(static_cast<Index>(p)) || !wanted(static_cast<Index>(q))) continue;
      const Real d = mag[p].norm() * mag[q].norm();
      if (d > 0 && mag[p].dot(mag[q]) / d > min_overlap) out.emplace_back(static_cast<Index>(p), static_cast<Index>(q));
    }
  return out;
}

Status add_cross_terms(const World& w, const Makeup& mk, const AnalysisView& v, const ResponseSampling& sampling,
                       const std::vector<std::pair<Index, Index>>& pairs, FeatureResponse* r,
                       const std::function<void(int, int)>& progress) {
  SimState rest = make_rest_state(w.model);
  Controls zero;
  zero.contraction.assign(static_cast<std::size_t>(w.rig.n_muscles()), 0.0);
  settle_static(w, zero, &rest);
  int done = 0;
  for (const auto& [p, q] : pairs) {
    std::vector<Real> c(r->params.size(), 0.0);
    for (Index i : {p, q}) {
      const EstimatorParameter& par = r->params[static_cast<std::size_t>(i)];
      c[static_cast<std::size_t>(i)] = par.is_jaw ? 10.0 : 0.6 * par.upper;
    }
    Controls ctl = zero;
    for (std::size_t i = 0; i < r->params.size(); ++i) {
      if (r->params[i].is_jaw) ctl.jaw_deg = c[i];
      else ctl.contraction[i] = c[i];
    }
    SimState s = rest;
    const StaticSettleSummary ss = settle_static(w, ctl, &s);
    if (!ss.converged)
      return Status::error("the model did not settle with " + r->params[static_cast<std::size_t>(p)].name + " and " +
                           r->params[static_cast<std::size_t>(q)].name + " together");
    const std::vector<Matrix2X> both = sampled_outlines(w, mk, v, sampling, s);
    CrossTerm t;
    t.p = std::min(p, q);
    t.q = std::max(p, q);
    // what the model predicts without this pair's term (other cross terms do not involve both)
    std::vector<CrossTerm> others;
    for (const CrossTerm& e : r->cross)
      if (!(e.p == t.p && e.q == t.q)) others.push_back(e);
    r->cross = others;
    const Real w2 = c[static_cast<std::size_t>(p)] * c[static_cast<std::size_t>(q)];
    for (std::size_t k = 0; k < r->contours.size(); ++k) t.term.push_back((both[k] - r->predict(k, c)) / w2);
    r->cross.push_back(std::move(t));
    ++done;
    if (progress) progress(done, static_cast<int>(pairs.size()));
  }
  return Status::success();
}

// the subject's side a muscle name ends with ("left", "right"), or "" for a midline muscle
static std::string muscle_side(const std::string& n) {
  if (n.size() > 5 && n.compare(n.size() - 5, 5, "_left") == 0) return "left";
  if (n.size() > 6 && n.compare(n.size() - 6, 6, "_right") == 0) return "right";
  return "";
}

// rule ties from the FACS table: a muscle the rules do not read follows a ruled muscle of the same
// side that the same action unit drives (AU 1: the medial frontalis strand with the inner frontalis)
std::vector<EstimatorOptions::Tie> default_rule_ties(const World& w) {
  const std::vector<std::string>& ruled = RuleEstimator::paper_muscles();
  std::vector<EstimatorOptions::Tie> ties;
  std::vector<std::string> tied;
  for (const ActionUnit& au : w.facs.aus)
    for (const MuscleWeight& lead : au.muscles) {
      const std::string& ln = w.rig.names[static_cast<std::size_t>(lead.muscle)];
      if (std::find(ruled.begin(), ruled.end(), ln) == ruled.end() || lead.weight <= 0) continue;
      for (const MuscleWeight& f : au.muscles) {
        const std::string& fn = w.rig.names[static_cast<std::size_t>(f.muscle)];
        if (std::find(ruled.begin(), ruled.end(), fn) != ruled.end()) continue;
        if (std::find(tied.begin(), tied.end(), fn) != tied.end() || muscle_side(fn) != muscle_side(ln) || muscle_side(fn).empty()) continue;
        ties.push_back({fn, ln, f.weight / lead.weight});
        tied.push_back(fn);
      }
    }
  return ties;
}


// model ties from the FACS table: two muscles of one side that only one action unit contracts, and
// always together, in the ratio of their weights (AU 1: the medial frontalis strand follows the inner
// frontalis; AU 2: the central frontalis follows the outer; AU 4: the procerus follows the right
// corrugator): the follower takes the leader's value
std::vector<EstimatorOptions::Tie> facs_model_ties(const World& w) {
  // per muscle: the action units that contract it (directly contracted muscles never tie)
  std::vector<std::vector<std::size_t>> used_by(static_cast<std::size_t>(w.rig.n_muscles()));
  std::vector<bool> direct(static_cast<std::size_t>(w.rig.n_muscles()), false);
  for (std::size_t a = 0; a < w.facs.aus.size(); ++a)
    for (const MuscleWeight& m : w.facs.aus[a].muscles) used_by[static_cast<std::size_t>(m.muscle)].push_back(a);
  for (const ExpressionDef& e : w.facs.expressions)
    for (const MuscleWeight& m : e.muscles) direct[static_cast<std::size_t>(m.muscle)] = true;
  auto only_in = [&](Index m, std::size_t a) {
    const auto& u = used_by[static_cast<std::size_t>(m)];
    return !direct[static_cast<std::size_t>(m)] && u.size() == 1 && u[0] == a;
  };
  std::vector<EstimatorOptions::Tie> ties;
  for (std::size_t a = 0; a < w.facs.aus.size(); ++a) {
    const auto& ms = w.facs.aus[a].muscles;
    for (const MuscleWeight& lead : ms) {
      const std::string& ln = w.rig.names[static_cast<std::size_t>(lead.muscle)];
      if (muscle_side(ln).empty() || lead.weight <= 0 || !only_in(lead.muscle, a)) continue;
      // the leader is the strongest muscle of its side in the unit
      bool strongest = true;
      for (const MuscleWeight& o : ms)
        if (o.muscle != lead.muscle && muscle_side(w.rig.names[static_cast<std::size_t>(o.muscle)]) == muscle_side(ln) &&
            (o.weight > lead.weight || (o.weight == lead.weight && o.muscle < lead.muscle)))
          strongest = false;
      if (!strongest) continue;
      for (const MuscleWeight& f : ms) {
        const std::string& fn = w.rig.names[static_cast<std::size_t>(f.muscle)];
        // a midline follower (procerus in AU 4) takes the first side's leader
        const bool midline = muscle_side(fn).empty() && muscle_side(ln) == "right";
        if (f.muscle == lead.muscle || (muscle_side(fn) != muscle_side(ln) && !midline) || !only_in(f.muscle, a)) continue;
        ties.push_back({fn, ln, f.weight / lead.weight});
      }
    }
  }
  return ties;
}

// the model estimator's vocabulary: the muscles the FACS table's expressions contract (through
// their action units or directly); the others (the action units no prototype uses: 11, 13, 14, 18,
// 22) are held at 0, because the make-up contours cannot tell them from the prototypes' muscles at the
// mouth corners (zygomaticus minor and levator anguli oris beside zygomaticus major)
std::vector<std::string> muscles_outside_expressions(const World& w) {
  std::vector<bool> used(static_cast<std::size_t>(w.rig.n_muscles()), false);
  for (const ExpressionDef& e : w.facs.expressions) {
    for (const AuWeight& a : e.aus)
      if (const ActionUnit* au = w.facs.find_au(a.au))
        for (const MuscleWeight& m : au->muscles) used[static_cast<std::size_t>(m.muscle)] = true;
    for (const MuscleWeight& m : e.muscles) used[static_cast<std::size_t>(m.muscle)] = true;
  }
  std::vector<std::string> out;
  if (w.facs.expressions.empty()) return out;
  for (std::size_t m = 0; m < used.size(); ++m)
    if (!used[m]) out.push_back(w.rig.names[m]);
  return out;
}

}  // namespace physface
