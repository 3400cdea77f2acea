// `import physface`: the solver, the FACS controller and the renderer from Python (pybind11).
// Arrays cross without copies where the layouts agree: a 3 x N column-major Eigen matrix is an
// (N, 3) row-major array, and an Image's bytes are an (H, W, 3) array; the buffers are handed to
// numpy with a capsule that frees them. The GIL is released during solves, steps and renders.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <mutex>
#include <stdexcept>

#include <filesystem>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "app/analysis_pipeline.h"
#include "app/face_view.h"
#include "physface/app/session.h"
#include "physface/io/image_io.h"
#include "physface/sim/forces.h"

#ifndef PHYSFACE_VERSION
#define PHYSFACE_VERSION "unknown"
#endif

namespace py = pybind11;

namespace physface::python {

// bad input: the CLI's exit 2, with its message
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
// a solve that did not converge, diverged or inverted an element: the CLI's exit 3
struct SolveError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

namespace {

py::array_t<double> positions_array(Matrix3X&& m) {
  auto* owner = new Matrix3X(std::move(m));
  py::capsule free_it(owner, [](void* p) { delete static_cast<Matrix3X*>(p); });
  const auto n = static_cast<py::ssize_t>(owner->cols());
  return py::array_t<double>({n, py::ssize_t{3}}, {py::ssize_t{3 * sizeof(double)}, py::ssize_t{sizeof(double)}},
                             owner->data(), free_it);
}

py::array_t<std::uint8_t> image_array(Image&& image) {
  auto* owner = new Image(std::move(image));
  py::capsule free_it(owner, [](void* p) { delete static_cast<Image*>(p); });
  const py::ssize_t h = owner->height, w = owner->width;
  return py::array_t<std::uint8_t>({h, w, py::ssize_t{3}}, {w * 3, py::ssize_t{3}, py::ssize_t{1}}, owner->rgb.data(), free_it);
}

// an (N, 3) float64 array as a 3 x N matrix, without a copy when it is C-contiguous float64
using PositionsIn = py::array_t<double, py::array::c_style | py::array::forcecast>;
Eigen::Map<const Matrix3X> positions_view(const PositionsIn& a, const char* what) {
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw InputError(std::string(what) + ": expected an (N, 3) array of positions");
  return {a.data(), 3, static_cast<Index>(a.shape(0))};
}

std::string number(double v) {
  char text[40];
  std::snprintf(text, sizeof text, "%.17g", v);
  return text;
}

}  // namespace

/// What a controls() call resolved: the request as the CLI would have it, and its contractions.
struct PyControls {
  ControlRequest request;
  Controls resolved;
};

class Face {
 public:
  Face(const std::string& scene, const std::vector<std::string>& overrides) {
    if (Status s = load_world(scene, overrides, &world_); !s) throw InputError(s.message);
    state_ = make_rest_state(world_.model);
    scratch_ = make_scratch(world_.model);
    current_.resolved.contraction.assign(static_cast<std::size_t>(world_.rig.n_muscles()), 0.0);
  }

  PyControls controls(const py::object& expression, const py::object& au, const py::object& muscles,
                      const py::object& jaw) const {
    // every value goes through the CLI's parsers, so range errors read as they do there
    PyControls c;
    auto add_expression = [&](const std::string& text) {
      ControlRequest::Expr x;
      if (Status s = parse_expression_arg(text, &x); !s) throw InputError(s.message);
      c.request.expressions.push_back(x);
    };
    if (py::isinstance<py::str>(expression)) {
      add_expression(expression.cast<std::string>());
    } else if (py::isinstance<py::dict>(expression)) {
      for (auto [k, v] : expression.cast<py::dict>()) add_expression(py::str(k).cast<std::string>() + ":" + number(v.cast<double>()));
    } else if (!expression.is_none()) {
      for (auto item : expression) add_expression(py::str(item).cast<std::string>());
    }
    auto add_au = [&](const std::string& text) {
      ControlRequest::Au a;
      if (Status s = parse_au_arg(text, &a); !s) throw InputError(s.message);
      c.request.aus.push_back(a);
    };
    if (py::isinstance<py::dict>(au)) {
      for (auto [k, v] : au.cast<py::dict>()) add_au(py::str(k).cast<std::string>() + ":" + number(v.cast<double>()));
    } else if (py::isinstance<py::int_>(au) || py::isinstance<py::str>(au)) {
      add_au(py::str(au).cast<std::string>());
    } else if (!au.is_none()) {
      for (auto item : au) add_au(py::str(item).cast<std::string>());
    }
    if (!muscles.is_none()) {
      if (!py::isinstance<py::dict>(muscles)) throw InputError("muscles: expected a dict of name -> contraction");
      for (auto [k, v] : muscles.cast<py::dict>()) {
        ControlRequest::Muscle m;
        const std::string text = py::str(k).cast<std::string>() + "=" + number(v.cast<double>());
        if (Status s = parse_muscle_arg(text, &m); !s) throw InputError(s.message);
        c.request.muscles.push_back(m);
      }
    }
    if (!jaw.is_none()) {
      const double deg = jaw.cast<double>();
      if (!std::isfinite(deg)) throw InputError("--jaw: '" + number(deg) + "' is not a finite number of degrees");
      c.request.jaw_deg = deg;
    }
    if (Status s = resolve_controls(world_.rig, world_.facs, c.request, &c.resolved); !s) throw InputError(s.message);
    return c;
  }

  // settles from rest under `c` with `solver` (static | newton | dynamic, or the scene's)
  SettleResult settle_checked(const PyControls& c, const std::string& solver) {
    std::lock_guard<std::mutex> lock(mutex_);
    const EquilibriumSolver saved = world_.scene.equilibrium.solver;
    if (solver == "static") world_.scene.equilibrium.solver = EquilibriumSolver::lbfgs;
    else if (solver == "newton") world_.scene.equilibrium.solver = EquilibriumSolver::newton;
    else if (solver == "dynamic") world_.scene.equilibrium.solver = EquilibriumSolver::dynamic;
    else if (!solver.empty()) throw InputError("--solver '" + solver + "': expected static, newton or dynamic");
    SettleResult r;
    Status s;
    {
      py::gil_scoped_release release;
      s = settle(world_, c.request, &r);
    }
    world_.scene.equilibrium.solver = saved;
    if (!s) throw InputError(s.message);
    if (!r.summary.usable()) throw SolveError(r.summary.message);
    if (Index bad = first_inverted_element(world_.model, r.state); bad >= 0)
      throw SolveError(describe_element(world_.model, bad) + " is inverted at equilibrium");
    return r;
  }

  py::array_t<double> equilibrium(const PyControls& c, const std::string& solver) {
    SettleResult r = settle_checked(c, solver);
    return positions_array(surface_positions(world_.model, r.state));
  }

  py::array_t<std::uint8_t> render(const PyControls& c, const std::string& view, const std::string& size, int supersample,
                                   const std::string& solver) {
    SettleResult r = settle_checked(c, solver);
    return draw_state(r.state, r.controls, view, size, supersample);
  }

  py::array_t<std::uint8_t> draw(const std::string& view, const std::string& size, int supersample) {
    return draw_state(state_, current_.resolved, view, size, supersample);
  }

  void set_controls(const PyControls& c) {
    current_ = c;
    apply_controls(world_.model, world_.rig, current_.resolved, state_);
  }

  void step(long n) {
    if (n < 0 || n > 100'000'000) throw InputError("step: n must lie in 0..100000000");
    const SimOptions& opt = world_.scene.sim;
    WatchdogReport report;
    {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mutex_);
      apply_controls(world_.model, world_.rig, current_.resolved, state_);
      for (long k = 0; k < n; ++k) {
        physface::step(world_.model, opt, state_, scratch_);
        // the watchdog every 100 steps and at the end, as the settle loop checks it
        if ((k + 1) % 100 == 0 || k + 1 == n) {
          report = check_state(world_.model, opt, world_.scene.watchdog, state_);
          if (!report.ok) break;
        }
      }
    }
    if (!report.ok && n > 0) {
      const std::string message = watchdog_message(world_.model, opt, state_, report);
      reset();
      throw SolveError(message + " (the state was reset to rest)");
    }
  }

  void reset() {
    state_ = make_rest_state(world_.model);
    apply_controls(world_.model, world_.rig, current_.resolved, state_);
  }

  py::dict state() const {
    py::dict d;
    d["t"] = state_.t;
    d["steps"] = state_.steps;
    d["positions"] = positions_array(Matrix3X(state_.x));
    d["velocities"] = positions_array(Matrix3X(state_.v));
    d["surface"] = positions_array(surface_positions(world_.model, state_));
    return d;
  }

  py::list muscles() const {
    py::list out;
    const MuscleRig& rig = world_.rig;
    for (Index k = 0; k < rig.n_muscles(); ++k) {
      py::dict m;
      m["name"] = rig.names[static_cast<std::size_t>(k)];
      m["type"] = muscle_type_name(rig.types[static_cast<std::size_t>(k)]);
      m["drive_nodes"] = rig.num[static_cast<std::size_t>(k)];
      out.append(m);
    }
    return out;
  }

  py::list action_units() const {
    py::list out;
    for (const auto& au : world_.facs.aus) {
      py::dict d, weights;
      for (const auto& mw : au.muscles) weights[py::str(world_.rig.names[static_cast<std::size_t>(mw.muscle)])] = mw.weight;
      d["id"] = au.id;
      d["name"] = au.name;
      d["muscles"] = weights;
      d["jaw_deg"] = au.jaw_deg;
      out.append(d);
    }
    return out;
  }

  py::list expressions() const {
    py::list out;
    for (const auto& e : world_.facs.expressions) {
      py::dict d, aus;
      for (const auto& a : e.aus) aus[py::int_(a.au)] = a.intensity;
      d["name"] = e.name;
      d["prototype"] = e.prototype;
      d["aus"] = aus;
      out.append(d);
    }
    return out;
  }

  py::array_t<int> triangles() const {
    auto* owner = new Matrix3Xi(world_.model.surface.triangles);
    py::capsule free_it(owner, [](void* p) { delete static_cast<Matrix3Xi*>(p); });
    return py::array_t<int>({static_cast<py::ssize_t>(owner->cols()), py::ssize_t{3}},
                            {py::ssize_t{3 * sizeof(int)}, py::ssize_t{sizeof(int)}}, owner->data(), free_it);
  }

  Index n_vertices() const { return world_.model.n_surface; }
  const World& world() const { return world_; }
  const std::string& name() const { return world_.scene.name; }

 private:
  py::array_t<std::uint8_t> draw_state(const SimState& state, const Controls& controls, const std::string& view,
                                       const std::string& size, int supersample) {
    Image image;
    Status s;
    {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mutex_);
      try {
        // one FaceView (one GL context) per Face, made again only when the size or sampling changes
        if (!view_ || view_size_ != size || view_supersample_ != supersample) {
          view_.reset();
          view_ = std::make_unique<FaceView>(world_, ViewArgs{view, size, supersample, "none"});
          view_size_ = size;
          view_supersample_ = supersample;
        } else if (Status v = view_->set_view(view); !v) {
          s = v;
        }
      } catch (const UsageError& e) {
        s = Status::error(e.message);
      }
      if (s) s = view_->draw(state, controls, &image);
    }
    if (!s) throw InputError(s.message);
    return image_array(std::move(image));
  }

  World world_;
  SimState state_;
  SimScratch scratch_;
  PyControls current_;
  std::unique_ptr<FaceView> view_;
  std::string view_size_;
  int view_supersample_ = 0;
  std::mutex mutex_;
};

py::dict compare(const PositionsIn& a, const PositionsIn& b) {
  const auto x = positions_view(a, "compare: a"), y = positions_view(b, "compare: b");
  if (x.cols() != y.cols())
    throw InputError("compare: a has " + std::to_string(x.cols()) + " vertices but b has " + std::to_string(y.cols()));
  if (x.cols() == 0) throw InputError("compare: the arrays have no vertices");
  const Eigen::RowVectorXd d = (x - y).colwise().norm();
  Index worst = 0;
  const double max = d.maxCoeff(&worst);
  py::dict out;
  out["max"] = max;
  out["rms"] = std::sqrt(d.squaredNorm() / static_cast<double>(d.size()));
  out["worst_vertex"] = worst;
  return out;
}

// frames from a path (video, image folder, synth-video directory) or a sequence of (H, W) / (H, W, 3)
// uint8 RGB arrays, as 8-bit grey like the command's reader; the camera.json of a directory
std::vector<cv::Mat> grey_frames(const py::object& frames, int max_frames, std::string* camera_path) {
  std::vector<cv::Mat> out;
  if (py::isinstance<py::str>(frames) || py::hasattr(frames, "__fspath__")) {
    const std::string path = py::str(frames).cast<std::string>();
    double fps = 0;
    std::string dir;
    if (Status s = read_frames(path, max_frames, &out, &fps, &dir); !s) throw InputError(s.message);
    if (std::filesystem::is_directory(path) && std::filesystem::exists(std::filesystem::path(path) / "camera.json"))
      *camera_path = (std::filesystem::path(path) / "camera.json").string();
    return out;
  }
  std::size_t k = 0;
  for (auto item : frames) {
    if (max_frames > 0 && static_cast<int>(k) >= max_frames) break;
    const auto a = py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>::ensure(item);
    if (!a || !(a.ndim() == 2 || (a.ndim() == 3 && a.shape(2) == 3)))
      throw InputError("analyze: frame " + std::to_string(k) + ": expected an (H, W) or (H, W, 3) uint8 array");
    const int h = static_cast<int>(a.shape(0)), w = static_cast<int>(a.shape(1));
    cv::Mat grey;
    if (a.ndim() == 2) {
      grey = cv::Mat(h, w, CV_8UC1, const_cast<std::uint8_t*>(a.data())).clone();
    } else {
      cv::cvtColor(cv::Mat(h, w, CV_8UC3, const_cast<std::uint8_t*>(a.data())), grey, cv::COLOR_RGB2GRAY);
    }
    if (!out.empty() && (grey.cols != out[0].cols || grey.rows != out[0].rows))
      throw InputError("analyze: frame " + std::to_string(k) + " is " + std::to_string(w) + "x" + std::to_string(h) +
                       ", frame 0 is " + std::to_string(out[0].cols) + "x" + std::to_string(out[0].rows));
    out.push_back(std::move(grey));
    ++k;
  }
  if (out.empty()) throw InputError("analyze: no frames");
  return out;
}

py::array_t<double> rows_array(std::vector<double>&& values, std::size_t rows) {
  auto* owner = new std::vector<double>(std::move(values));
  py::capsule free_it(owner, [](void* p) { delete static_cast<std::vector<double>*>(p); });
  const auto r = static_cast<py::ssize_t>(rows), c = static_cast<py::ssize_t>(rows ? owner->size() / rows : 0);
  return py::array_t<double>({r, c}, {c * py::ssize_t{sizeof(double)}, py::ssize_t{sizeof(double)}}, owner->data(), free_it);
}

py::dict analyze(const World& world, const py::object& frames, const py::object& camera, const py::object& contours,
                 const std::string& detector, int refine, double sparsity, double min_confidence, double landmark_stiffness,
                 int max_frames, const py::object& response) {
  if (detector != "landmarks" && detector != "haar") throw InputError("--detector '" + detector + "': expected landmarks or haar");
  if (refine < 0 || refine > 10) throw InputError("--refine must lie in 0..10");
  if (!(sparsity >= 0 && sparsity < 1)) throw InputError("--sparsity must lie in [0, 1)");
  if (!(min_confidence >= 0 && min_confidence <= 1)) throw InputError("--min-confidence must lie in 0..1");
  if (!(landmark_stiffness >= 0 && landmark_stiffness <= 100)) throw InputError("--landmark-stiffness must lie in 0..100");
  AnalysisOptions ao;
  ao.detector = detector;
  ao.refine = refine;
  ao.sparsity = sparsity;
  ao.min_confidence = min_confidence;
  ao.prior_stiffness = landmark_stiffness;
  if (!response.is_none()) {
    ao.response_cache = py::str(response).cast<std::string>();
    if (Status s = check_response_cache_path(ao.response_cache); !s) throw InputError("--response " + s.message);
  }
  std::string camera_path;
  const std::vector<cv::Mat> grey = grey_frames(frames, max_frames, &camera_path);
  const int width = grey[0].cols, height = grey[0].rows;
  if (width < 16 || height < 16) throw InputError("analyze: frames of " + std::to_string(width) + "x" + std::to_string(height) + " are too small");
  if (!camera.is_none()) camera_path = py::str(camera).cast<std::string>();
  if (!camera_path.empty()) {
    CameraFile cam;
    if (Status s = read_camera_json(camera_path, &cam); !s) throw InputError(s.message);
    if (cam.view.width != width || cam.view.height != height)
      throw InputError(camera_path + ": made for " + std::to_string(cam.view.width) + "x" + std::to_string(cam.view.height) +
                       " frames, the input is " + std::to_string(width) + "x" + std::to_string(height));
    ao.camera = cam;
    ao.camera_source = camera_path;
  }
  if (contours.is_none()) {
    ao.auto_init = true;
  } else {
    const std::string path = py::str(contours).cast<std::string>();
    if (Status s = read_contours_json(path, &ao.initial); !s) throw InputError(s.message);
    if (Status s = validate_contours(ao.initial, width, height); !s) throw InputError(path + ": " + s.message);
  }
  Makeup makeup;
  if (Status s = make_makeup(world, &makeup); !s) throw InputError(s.message);

  // as the command: the estimators' small products run on one thread (faster on two busy cores,
  // and the same sums in the same order, so the same estimates)
  Eigen::setNbThreads(1);
  std::vector<FrameAnalysis> results;
  std::ostringstream log;
  std::vector<std::string> names;
  bool rules_on = false, landmarks = false;
  try {
    py::gil_scoped_release release;
    AnalysisPipeline pipeline(world, makeup, grey[0], ao, log);
    for (const auto& p : pipeline.parameters()) names.push_back(p.name);
    rules_on = pipeline.rules_on();
    landmarks = pipeline.landmark_mode();
    for (const cv::Mat& f : grey) results.push_back(pipeline.next(f));
  } catch (const UsageError& e) {
    throw InputError(e.message);
  }
  const std::size_t n = results.size();
  std::vector<double> model, rules, head, residual, confidence;
  std::vector<bool> flagged;
  int n_flagged = 0;
  for (const FrameAnalysis& r : results) {
    model.insert(model.end(), r.model.values.begin(), r.model.values.end());
    rules.insert(rules.end(), r.rules.values.begin(), r.rules.values.end());
    head.insert(head.end(), {r.model.head.tx, r.model.head.ty, r.model.head.roll_deg, r.model.head.scale});
    residual.push_back(r.model.rms_residual);
    confidence.push_back(r.confidence.value);
    flagged.push_back(r.flagged);
    n_flagged += r.flagged;
  }
  if (2 * n_flagged > static_cast<int>(n))
    throw SolveError("analyze: tracking lost in " + std::to_string(n_flagged) + " of " + std::to_string(n) +
                     " frames (confidence below " + number(min_confidence) + ")");
  py::dict out;
  out["parameters"] = names;
  out["model"] = rows_array(std::move(model), n);
  out["rules"] = rules_on ? py::object(rows_array(std::move(rules), n)) : py::object(py::none());
  out["head"] = rows_array(std::move(head), n);
  out["rms_residual"] = py::array_t<double>(static_cast<py::ssize_t>(n), residual.data());
  out["confidence"] = py::array_t<double>(static_cast<py::ssize_t>(n), confidence.data());
  py::array_t<bool> f(static_cast<py::ssize_t>(n));
  for (std::size_t k = 0; k < n; ++k) f.mutable_at(static_cast<py::ssize_t>(k)) = flagged[k];
  out["flagged"] = f;
  out["features"] = landmarks ? "landmarks (dlib 68-point predictor)" : "make-up contours";
  out["log"] = log.str();
  return out;
}

py::array_t<std::uint8_t> read_png_array(const std::string& path) {
  Image image;
  if (Status s = read_png(path, &image); !s) throw InputError(s.message);
  return image_array(std::move(image));
}

void write_png_array(const std::string& path, const py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>& a) {
  if (a.ndim() != 3 || a.shape(2) != 3) throw InputError("write_png: expected an (H, W, 3) uint8 array");
  Image image;
  image.height = static_cast<int>(a.shape(0));
  image.width = static_cast<int>(a.shape(1));
  image.rgb.assign(a.data(), a.data() + a.size());
  if (Status s = write_png(path, image); !s) throw InputError(s.message);
}

}  // namespace physface::python

namespace {
const char* kAnalyzeDoc =
    "Track facial features in frames with snakes and estimate the muscle contractions (T&W90 §6), as\n"
    "`physface analyze INPUT --auto-init` does. frames: a path (video, image folder, synth-video directory)\n"
    "or a sequence of (H, W) or (H, W, 3) uint8 RGB arrays. camera: a synthetic sequence's camera.json\n"
    "(a directory's own is found); contours: an initial_contours.json, else the model's outlines\n"
    "(synthetic input) or dlib's landmarks (footage; detector='haar' for the paper's make-up contours).\n"
    "Returns a dict: parameters (names), model (F, P) contractions of the model-based estimator, rules\n"
    "(F, P) or None, head (F, 4) tx_px, ty_px, roll_deg, scale, rms_residual, confidence and flagged (F,),\n"
    "features, log. Frame 0 is the calibration (zeros). response: a cache file for the model's feature\n"
    "response (read if valid, else written; --response). Raises InputError on bad input and SolveError\n"
    "when tracking is lost in more than half the frames.";
}  // namespace

PYBIND11_MODULE(physface, m) {
  using namespace physface::python;
  static const std::string kModuleAnalyzeDoc = std::string(kAnalyzeDoc) + "\nOn the default face; face.analyze() on a loaded scene.";
  m.doc() =
      "physface: physically based facial animation (Terzopoulos & Waters 1990) from Python.\n\n"
      "    face = physface.load_scene()                      # the default face\n"
      "    c = face.controls(expression='happiness', au={12: 0.5}, jaw=4)\n"
      "    x = face.equilibrium(c)                           # (N, 3) float64, centimetres\n"
      "    img = face.render(c, view='oblique', size='256x256')  # (H, W, 3) uint8\n\n"
      "Bad input raises physface.InputError (a ValueError) with the command line's message; a\n"
      "solve that does not converge raises physface.SolveError.";
  m.attr("__version__") = PHYSFACE_VERSION;
  py::register_exception<InputError>(m, "InputError", PyExc_ValueError);
  py::register_exception<SolveError>(m, "SolveError", PyExc_RuntimeError);

  py::class_<PyControls>(m, "Controls", "Resolved controls: each muscle's contraction and the jaw angle.")
      .def_property_readonly(
          "contractions",
          [](const PyControls& c) { return py::array_t<double>(static_cast<py::ssize_t>(c.resolved.contraction.size()), c.resolved.contraction.data()); },
          "per muscle (in face.muscles() order), 0..1")
      .def_property_readonly("jaw", [](const PyControls& c) { return c.resolved.jaw_deg; }, "jaw rotation, degrees")
      .def("__repr__", [](const PyControls& c) {
        int active = 0;
        for (double v : c.resolved.contraction) active += v > 0;
        return "<physface.Controls: " + std::to_string(active) + " muscles contracted, jaw " + std::to_string(c.resolved.jaw_deg) + " deg>";
      });

  py::class_<Face>(m, "Face", "A loaded scene: the built lattice, its muscles and FACS table, and a simulation state.")
      .def_property_readonly("name", &Face::name, "the scene's name")
      .def_property_readonly("n_vertices", &Face::n_vertices, "vertices of the epidermis (rows of equilibrium())")
      .def_property_readonly("triangles", &Face::triangles, "(M, 3) int32 vertex ids of the epidermis, counter-clockwise")
      .def("controls", &Face::controls, py::arg("expression") = py::none(), py::arg("au") = py::none(),
           py::arg("muscles") = py::none(), py::arg("jaw") = py::none(),
           "Resolve controls as the command line does. expression: 'happiness', 'happiness:1.5', a list of those\n"
           "or a dict name -> emphasis; au: 12, a list, or a dict id -> intensity; muscles: a dict name ->\n"
           "contraction 0..1; jaw: degrees. Contributions sum and saturate. Raises InputError.")
      .def("equilibrium", &Face::equilibrium, py::arg("controls"), py::arg("solver") = "",
           "Settle from rest under the controls and return the epidermis as an (N, 3) float64 array (cm), in\n"
           "the scene mesh's vertex order. solver: 'static' (L-BFGS + Newton), 'newton', 'dynamic' (the\n"
           "paper's RK2 relaxation), or '' for the scene's. Raises SolveError when it does not settle.")
      .def("render", &Face::render, py::arg("controls"), py::arg("view") = "frontal", py::arg("size") = "512x512",
           py::arg("supersample") = 2, py::arg("solver") = "",
           "Settle like equilibrium() and draw the Gouraud-shaded still: an (H, W, 3) uint8 RGB array, the same\n"
           "pixels `physface render` writes. view: frontal | oblique | 'AZ,EL'; size: 'WxH'.")
      .def("set_controls", &Face::set_controls, py::arg("controls"), "Drive the simulation state with these controls (for step()).")
      .def("step", &Face::step, py::arg("n") = 1,
           "Advance the state n time steps of the scene's integrator under the current controls. Raises\n"
           "SolveError (and resets the state) when the watchdog stops a diverging run.")
      .def("reset", &Face::reset, "Back to the rest state (the current controls stay).")
      .def_property_readonly("state", &Face::state,
                             "dict: t, steps, positions and velocities of every node (n_nodes, 3), surface (N, 3)")
      .def("draw", &Face::draw, py::arg("view") = "frontal", py::arg("size") = "512x512", py::arg("supersample") = 2,
           "Draw the current state (after step()) as an (H, W, 3) uint8 array.")
      .def("muscles", &Face::muscles, "list of dicts: name, type, drive_nodes")
      .def("action_units", &Face::action_units, "list of dicts: id, name, muscles (name -> weight), jaw_deg")
      .def("expressions", &Face::expressions, "list of dicts: name, prototype, aus (id -> intensity)")
      .def(
          "analyze",
          [](const Face& f, const py::object& frames, const py::object& camera, const py::object& contours,
             const std::string& detector, int refine, double sparsity, double min_confidence, double landmark_stiffness,
             int max_frames, const py::object& response) {
            return analyze(f.world(), frames, camera, contours, detector, refine, sparsity, min_confidence,
                           landmark_stiffness, max_frames, response);
          },
          py::arg("frames"), py::arg("camera") = py::none(), py::arg("contours") = py::none(),
          py::arg("detector") = "landmarks", py::arg("refine") = 2, py::arg("sparsity") = 0.04,
          py::arg("min_confidence") = 0.5, py::arg("landmark_stiffness") = 0.1, py::arg("max_frames") = 0,
          py::arg("response") = py::none(), kAnalyzeDoc);

  m.def(
      "load_scene",
      [](const py::object& path, const std::vector<std::string>& overrides) {
        return std::make_unique<Face>(path.is_none() ? std::string("face") : py::str(path).cast<std::string>(), overrides);
      },
      py::arg("path") = py::none(), py::arg("overrides") = std::vector<std::string>{},
      "Load a scene: None for the default face, a built-in name (face, patch, lattice) or a scene .toml path.\n"
      "overrides: 'section.key=value' strings, as --set. Raises InputError naming the file and field.");
  m.def(
      "analyze",
      [](const py::object& frames, const py::object& camera, const py::object& contours, const std::string& detector,
         int refine, double sparsity, double min_confidence, double landmark_stiffness, int max_frames,
         const py::object& response) {
        static std::unique_ptr<Face> face;  // the default face, built on first use
        if (!face) face = std::make_unique<Face>("face", std::vector<std::string>{});
        return analyze(face->world(), frames, camera, contours, detector, refine, sparsity, min_confidence,
                       landmark_stiffness, max_frames, response);
      },
      py::arg("frames"), py::arg("camera") = py::none(), py::arg("contours") = py::none(), py::arg("detector") = "landmarks",
      py::arg("refine") = 2, py::arg("sparsity") = 0.04, py::arg("min_confidence") = 0.5,
      py::arg("landmark_stiffness") = 0.1, py::arg("max_frames") = 0, py::arg("response") = py::none(),
      kModuleAnalyzeDoc.c_str());
  m.def("read_png", &read_png_array, py::arg("path"), "An 8-bit PNG as an (H, W, 3) uint8 RGB array.");
  m.def("write_png", &write_png_array, py::arg("path"), py::arg("image"),
        "Write an (H, W, 3) uint8 RGB array as PNG (through a temporary file: all or nothing).");
  m.def("compare", &compare, py::arg("a"), py::arg("b"),
        "Vertex distances between two (N, 3) position arrays: dict max, rms, worst_vertex.");
}
