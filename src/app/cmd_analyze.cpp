// synth-video and analyze: facial image analysis (T&W90 §6, Fig. 7).
//
// synth-video renders the model with dark make-up on its features (the paper's subject wore it on
// the lips, eyebrows and nasolabial furrows) over an animation, every frame a settled state, and
// writes the frames with the true contractions. analyze tracks the features with snakes, estimates
// the contractions with the paper's rules and with the model-based fit, drives the model with them
// and writes Fig. 7-style panels.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <numeric>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/highgui.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "app/analysis_io.h"
#include "app/analysis_model.h"
#include "app/analysis_pipeline.h"
#include "app/commands.h"
#include "app/face_init.h"
#include "app/face_view.h"
#include "physface/facs/timeline.h"
#include "physface/io/image_io.h"
#include "physface/io/timeline_io.h"
#include "physface/render/contact_sheet.h"

namespace physface {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// a one-line progress bar on stderr when it is a terminal
class Progress {
 public:
  explicit Progress(std::string what) : what_(std::move(what)), tty_(isatty(STDERR_FILENO)) {}
  void update(int done, int total, const std::string& note = "") {
    if (!tty_ || total <= 0) return;
    const int width = 28, filled = static_cast<int>(static_cast<long>(width) * done / total);
    std::cerr << "\r" << what_ << " [" << std::string(filled, '#') << std::string(width - filled, ' ') << "] " << done << "/"
              << total << " " << note << "   " << std::flush;
    shown_ = true;
  }
  void finish() {
    if (shown_) std::cerr << "\n";
    shown_ = false;
  }
  ~Progress() { finish(); }

 private:
  std::string what_;
  bool tty_;
  bool shown_ = false;
};

void load_face_world(const SceneArgs& args, World* w, Makeup* mk) {
  load_world_or_throw(args, w);
  print_warnings(*w);
  if (Status s = make_makeup(*w, mk); !s) throw UsageError{s.message};
}

std::vector<Real> truth_row(const World& w, const Controls& c) {
  std::vector<Real> v(c.contraction.begin(), c.contraction.end());
  v.resize(static_cast<std::size_t>(w.rig.n_muscles()), 0.0);
  v.push_back(c.jaw_deg);
  return v;
}

std::vector<std::string> param_header(const World& w) {
  std::vector<std::string> h;
  for (const EstimatorParameter& p : estimator_parameters(w)) h.push_back(p.name);
  return h;
}

// ---------------------------------------------------------------- drawing

cv::Mat grey_to_bgr(const cv::Mat& grey, int scale) {
  cv::Mat big, bgr;
  cv::resize(grey, big, cv::Size(), scale, scale, cv::INTER_NEAREST);
  cv::cvtColor(big, bgr, cv::COLOR_GRAY2BGR);
  return bgr;
}

void draw_contours(cv::Mat* bgr, const std::vector<FeatureContour>& cs, int scale, const cv::Scalar& colour) {
  for (const FeatureContour& c : cs) {
    const Index n = c.points.cols();
    const Index segs = c.closed ? n : n - 1;
    for (Index i = 0; i < segs; ++i) {
      const Index j = (i + 1) % n;
      const cv::Point2d a((c.points(0, i) + 0.5) * scale, (c.points(1, i) + 0.5) * scale);
      const cv::Point2d b((c.points(0, j) + 0.5) * scale, (c.points(1, j) + 0.5) * scale);
      cv::line(*bgr, a, b, colour, 1, cv::LINE_AA);
    }
  }
}

Image bgr_to_image(const cv::Mat& bgr) {
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  Image im;
  im.width = rgb.cols;
  im.height = rgb.rows;
  im.rgb.assign(rgb.data, rgb.data + static_cast<std::size_t>(rgb.total() * 3));
  return im;
}

// -P scaled to 0..255 (bright = strong edge, as Fig. 7(b) shows the negative potential)
cv::Mat potential_grey(const Potential& P) {
  cv::Mat m(P.height(), P.width(), CV_64F);
  for (int j = 0; j < P.height(); ++j)
    for (int i = 0; i < P.width(); ++i) m.at<double>(j, i) = -P.at(i, j);
  std::vector<double> v(m.begin<double>(), m.end<double>());
  std::nth_element(v.begin(), v.begin() + static_cast<long>(0.995 * (v.size() - 1)), v.end());
  const double top = std::max(v[static_cast<std::size_t>(0.995 * (v.size() - 1))], 1e-9);
  cv::Mat g;
  m.convertTo(g, CV_8U, 255.0 / top);
  return g;
}

// line chart of several series (frames on x), for the accuracy and timing figures
struct Series {
  std::string name;
  std::vector<double> y;
  cv::Scalar colour;
  bool dashed = false;
};

cv::Mat plot_panel(const std::string& title, const std::vector<Series>& series, double ymin, double ymax, int w = 360,
                   int h = 200) {
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  const int l = 40, r = 8, t = 22, b = 22;
  cv::rectangle(img, cv::Point(l, t), cv::Point(w - r, h - b), cv::Scalar(0, 0, 0), 1);
  cv::putText(img, title, cv::Point(l, 15), cv::FONT_HERSHEY_SIMPLEX, 0.42, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  if (ymax <= ymin) ymax = ymin + 1;
  for (int k = 0; k <= 2; ++k) {
    const double v = ymin + (ymax - ymin) * k / 2.0;
    const int y = h - b - static_cast<int>((h - t - b) * k / 2.0);
    std::ostringstream s;
    s << std::setprecision(3) << v;
    cv::putText(img, s.str(), cv::Point(2, y + 4), cv::FONT_HERSHEY_SIMPLEX, 0.33, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  std::size_t n = 0;
  for (const Series& s : series) n = std::max(n, s.y.size());
  if (n < 2) return img;
  auto px = [&](std::size_t i, double v) {
    return cv::Point2d(l + (w - l - r) * static_cast<double>(i) / static_cast<double>(n - 1),
                       h - b - (h - t - b) * (std::clamp(v, ymin, ymax) - ymin) / (ymax - ymin));
  };
  int legend = 0;
  for (const Series& s : series) {
    for (std::size_t i = 1; i < s.y.size(); ++i) {
      if (!std::isfinite(s.y[i - 1]) || !std::isfinite(s.y[i])) continue;
      if (s.dashed && i % 2) continue;
      cv::line(img, px(i - 1, s.y[i - 1]), px(i, s.y[i]), s.colour, 2, cv::LINE_AA);
    }
    cv::putText(img, s.name, cv::Point(l + 6 + 90 * legend++, h - 6), cv::FONT_HERSHEY_SIMPLEX, 0.36, s.colour, 1,
                cv::LINE_AA);
  }
  return img;
}

cv::Mat tile_plots(const std::vector<cv::Mat>& plots, int columns) {
  if (plots.empty()) return {};
  const int rows = static_cast<int>((plots.size() + columns - 1) / columns);
  cv::Mat sheet(rows * plots[0].rows, columns * plots[0].cols, CV_8UC3, cv::Scalar(255, 255, 255));
  for (std::size_t i = 0; i < plots.size(); ++i)
    plots[i].copyTo(sheet(cv::Rect(static_cast<int>(i % columns) * plots[0].cols, static_cast<int>(i / columns) * plots[0].rows,
                                   plots[0].cols, plots[0].rows)));
  return sheet;
}

Status write_bgr_png(const std::string& path, const cv::Mat& bgr) { return write_png(path, bgr_to_image(bgr)); }

// ---------------------------------------------------------------- interactive drawing (--draw)

std::vector<FeatureContour> draw_contours_with_mouse(const cv::Mat& frame) {
  if (!std::getenv("DISPLAY") && !std::getenv("WAYLAND_DISPLAY"))
    throw UsageError{"--draw needs a display (DISPLAY is not set); draw the contours elsewhere and pass --contours FILE"};
  const int scale = std::max(1, 768 / std::max(frame.cols, frame.rows));
  struct State {
    std::vector<cv::Point2d> points;
    int scale = 1;
  } st;
  st.scale = scale;
  const std::string win = "physface analyze --draw";
  cv::namedWindow(win, cv::WINDOW_AUTOSIZE);
  cv::setMouseCallback(
      win,
      [](int event, int x, int y, int, void* data) {
        auto* s = static_cast<State*>(data);
        if (event == cv::EVENT_LBUTTONDOWN) s->points.emplace_back((x + 0.5) / s->scale - 0.5, (y + 0.5) / s->scale - 0.5);
      },
      &st);
  std::vector<FeatureContour> out;
  const std::vector<std::string>& names = feature_contour_names();
  std::size_t k = 0;
  bool closed = names[0] != "hairline";
  while (k < names.size()) {
    cv::Mat img = grey_to_bgr(frame, scale);
    draw_contours(&img, out, scale, cv::Scalar(0, 0, 255));
    for (std::size_t i = 0; i < st.points.size(); ++i) {
      const cv::Point2d p((st.points[i].x + 0.5) * scale, (st.points[i].y + 0.5) * scale);
      cv::circle(img, p, 2, cv::Scalar(0, 255, 255), -1);
      if (i) cv::line(img, cv::Point2d((st.points[i - 1].x + 0.5) * scale, (st.points[i - 1].y + 0.5) * scale), p,
                      cv::Scalar(0, 255, 255), 1, cv::LINE_AA);
    }
    const std::string help = names[k] + (closed ? " (closed)" : " (open)") +
                             ": click points; Enter = done, c = open/closed, Backspace = undo, s = skip, Esc = cancel";
    cv::putText(img, help, cv::Point(6, 16), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 255, 0), 1, cv::LINE_AA);
    cv::imshow(win, img);
    const int key = cv::waitKey(30);
    if (key < 0) continue;
    if (key == 27) {
      cv::destroyWindow(win);
      throw UsageError{"--draw: cancelled"};
    }
    if (key == 'c') closed = !closed;
    if ((key == 8 || key == 127) && !st.points.empty()) st.points.pop_back();
    if (key == 's' || key == 13 || key == 10) {
      if (key != 's' && st.points.size() >= 2) {
        FeatureContour c;
        c.name = names[k];
        c.closed = closed;
        c.points.resize(2, static_cast<Index>(st.points.size()));
        for (std::size_t i = 0; i < st.points.size(); ++i) c.points.col(static_cast<Index>(i)) << st.points[i].x, st.points[i].y;
        out.push_back(std::move(c));
      }
      st.points.clear();
      ++k;
      closed = k < names.size() && names[k] != "hairline";
    }
  }
  cv::destroyWindow(win);
  return out;
}

struct Accuracy {
  std::string estimator, param;
  double rms = 0, r = 0, max_abs = 0, truth_max = 0;
  bool estimated = true;  // false (model): not identifiable or outside the vocabulary; held at 0
};

}  // namespace

// ================================================================ synth-video

Runner add_synth_video(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "synth-video", "render a synthetic analysis sequence: the model with dark make-up on its features, true contractions");
  struct Args {
    SceneArgs scene;
    std::string script, expression, out, size = "256x256";
    int frames = 0, seed = 1, supersample = 2;
    bool bare = false;
    double noise = 0, blur = 0, head_translation = 0, head_rotation = 0, fps = 25;
    bool video = false;
  };
  auto a = std::make_shared<Args>();
  a->scene.add(sub);
  sub->add_option("--script", a->script, "animation script (.toml, as for animate)");
  sub->add_option("--expression", a->expression,
                  "NAME[:EMPHASIS]: relaxed -> apex (40 %) -> hold -> relaxed (60-100 %) instead of a script");
  sub->add_option("--frames", a->frames, "number of frames (default: the script's frame rate, or 16)");
  sub->add_option("-o,--output", a->out, "output directory")->required();
  sub->add_option("--size", a->size, "frame size WxH (the paper: 256x256)")->capture_default_str();
  sub->add_option("--noise", a->noise, "Gaussian image noise, grey levels (sigma)")->capture_default_str();
  sub->add_option("--blur", a->blur, "Gaussian blur before the noise, pixels (sigma)")->capture_default_str();
  sub->add_option("--head-translation", a->head_translation, "largest head translation in the image, pixels")
      ->capture_default_str();
  sub->add_option("--head-rotation", a->head_rotation, "largest in-plane head rotation, degrees")->capture_default_str();
  sub->add_option("--seed", a->seed, "noise seed")->capture_default_str();
  sub->add_option("--supersample", a->supersample, "anti-aliasing of the renderer (1..4)")->capture_default_str();
  sub->add_flag("--bare", a->bare, "render the skin without the make-up (for footage-style analysis with landmarks)");
  sub->add_flag("--video", a->video, "also write video.mp4 of the frames");
  sub->add_option("--fps", a->fps, "frame rate written with the video")->capture_default_str();
  return [a] {
    const auto t0 = std::chrono::steady_clock::now();
    if (a->script.empty() == a->expression.empty()) throw UsageError{"synth-video: give exactly one of --script or --expression"};
    int width = 0, height = 0;
    parse_size(a->size, &width, &height);
    if (!(a->noise >= 0 && a->noise <= 100)) throw UsageError{"--noise must lie in [0, 100] grey levels"};
    if (!(a->blur >= 0 && a->blur <= 20)) throw UsageError{"--blur must lie in [0, 20] px"};
    if (!(a->head_translation >= 0 && a->head_translation <= 0.25 * std::min(width, height)))
      throw UsageError{"--head-translation must lie in [0, a quarter of the frame]"};
    if (!(std::abs(a->head_rotation) <= 30)) throw UsageError{"--head-rotation must lie in [-30, 30] degrees"};
    if (a->frames != 0 && (a->frames < 2 || a->frames > 100000)) throw UsageError{"--frames must lie in 2..100000"};
    if (a->supersample < 1 || a->supersample > 4) throw UsageError{"--supersample must lie in 1..4"};
    if (!(a->fps > 0 && a->fps <= 240)) throw UsageError{"--fps must lie in (0, 240]"};
    // the animation: a script, or one expression up and down
    Timeline timeline;
    if (!a->script.empty()) {
      if (Status s = load_timeline(a->script, &timeline); !s) throw UsageError{s.message};
    } else {
      ControlRequest::Expr e;
      if (Status s = parse_expression_arg(a->expression, &e); !s) throw UsageError{"--expression: " + s.message};
      TimelineEvent ev;
      ev.request.expressions.push_back({e.name, e.emphasis});
      ev.start = 0;
      ev.apex = 0.4;
      ev.release = 0.6;
      ev.end = 1.0;
      ev.source = "--expression " + a->expression;
      timeline.duration = 1.0;
      timeline.events.push_back(ev);
    }
    World w;
    Makeup mk;
    load_face_world(a->scene, &w, &mk);
    for (const TimelineEvent& e : timeline.events) {
      Controls c;
      if (Status s = resolve_controls(w.rig, w.facs, e.request, &c); !s) throw UsageError{e.source + ": " + s.message};
    }
    int n = a->frames;
    if (n == 0) {
      n = a->script.empty() ? 16
                            : static_cast<int>(std::floor(timeline.duration / (timeline.frame_every * w.scene.sim.dt) + 1e-9)) + 1;
      n = std::max(n, 2);
    }
    StagedDirectory out(a->out);
    AnalysisView view = default_analysis_view(w, width, height);
    const Eigen::Vector2d centre = head_centre(w, view);
    AnalysisRenderer renderer(w, &mk, view, a->supersample);
    std::unique_ptr<VideoSink> video;
    if (a->video) {
      Status s;
      video = VideoSink::open(out.path("video.mp4"), a->fps, width, height, &s);
      if (!video) throw UsageError{s.message};
    }
    CsvTable truth;
    truth.header = {"frame", "time_s"};
    for (const std::string& h : param_header(w)) truth.header.push_back(h);
    for (const char* h : {"head_tx_px", "head_ty_px", "head_roll_deg"}) truth.header.push_back(h);
    json frames_json = json::array();
    SimState state = make_rest_state(w.model);
    Progress progress("synth-video");
    int worst_iterations = 0;
    for (int k = 0; k < n; ++k) {
      const Real t = timeline.duration * k / (n - 1);
      Controls c;
      if (Status s = resolve_controls(w.rig, w.facs, timeline.at(t), &c); !s) throw UsageError{s.message};
      const StaticSettleSummary ss = settle_static(w, c, &state);
      if (!ss.converged)
        throw UsageError{"frame " + std::to_string(k) + ": the model did not settle (residual force " +
                         std::to_string(ss.max_force) + ")"};
      if (Index bad = first_inverted_element(w.model, state); bad >= 0)
        throw UsageError{"frame " + std::to_string(k) + ": volume element " + std::to_string(bad) +
                         " is inverted; lower the emphasis"};
      worst_iterations = std::max(worst_iterations, ss.iterations);
      const HeadPose pose = head_path(k, n, a->head_translation, a->head_rotation);
      cv::Mat grey;
      if (Status s = render_synthetic_frame(renderer, view, state, c, pose, centre, a->blur, a->noise,
                                            static_cast<unsigned>(a->seed) * 7919u + static_cast<unsigned>(k), &grey, !a->bare);
          !s)
        throw UsageError{s.message};
      char name[40];
      std::snprintf(name, sizeof name, "frames/frame_%06d.png", k);
      cv::Mat bgr;
      cv::cvtColor(grey, bgr, cv::COLOR_GRAY2BGR);
      if (Status s = write_bgr_png(out.path(name), bgr); !s) throw UsageError{s.message};
      if (video)
        if (Status s = video->write(bgr_to_image(bgr)); !s) throw UsageError{s.message};
      // truth: contractions, head pose, and the projected outlines where the image edges are
      std::vector<double> row = {static_cast<double>(k), t};
      for (Real v : truth_row(w, c)) row.push_back(v);
      row.push_back(pose.tx);
      row.push_back(pose.ty);
      row.push_back(pose.roll_deg);
      truth.rows.push_back(row);
      std::vector<FeatureContour> outlines = project_outlines(w, mk, view, state);
      for (FeatureContour& o : outlines) apply_head_pose(pose, centre, &o.points);
      if (k == 0)
        if (Status s = write_text_file(out.path("initial_contours.json"), contours_json(outlines)); !s) throw UsageError{s.message};
      frames_json.push_back({{"frame", k}, {"contours", json::parse(contours_json(outlines, -1))["contours"]}});
      progress.update(k + 1, n);
    }
    progress.finish();
    if (video)
      if (Status s = video->close(); !s) throw UsageError{s.message};
    CameraFile cam;
    cam.view = view;
    cam.head_centre = centre;
    cam.scene = w.scene.name;
    if (Status s = write_text_file(out.path("truth.csv"), csv_text(truth)); !s) throw UsageError{s.message};
    if (Status s = write_text_file(out.path("camera.json"), camera_json(cam)); !s) throw UsageError{s.message};
    if (Status s = write_text_file(out.path("truth_contours.json"), json{{"frames", frames_json}}.dump() + "\n"); !s)
      throw UsageError{s.message};
    json info{{"frames", n},
              {"size", {width, height}},
              {"noise_sigma", a->noise},
              {"blur_sigma", a->blur},
              {"head_translation_px", a->head_translation},
              {"head_rotation_deg", a->head_rotation},
              {"seed", a->seed},
              {"bare", a->bare},
              {"animation", a->script.empty() ? "--expression " + a->expression : a->script},
              {"duration_s", timeline.duration},
              {"settle", "static equilibrium (L-BFGS, residual force < 1e-5) every frame, warm-started"},
              {"makeup", "hairline, brows, nasolabial furrows, nose tip, lips, chin boss (dark vertex paint, cut edges)"}};
    if (Status s = write_text_file(out.path("synthetic.json"), info.dump(1) + "\n"); !s) throw UsageError{s.message};
    out.commit();
    std::cout << "rendered " << n << " frames of " << width << "x" << height << " into " << out.final_dir()
              << " (noise " << a->noise << ", blur " << a->blur << ", head motion up to " << a->head_translation << " px / "
              << a->head_rotation << " deg) in " << std::fixed << std::setprecision(1) << since(t0) << " s\n";
    return 0;
  };
}

// ================================================================ analyze

Runner add_analyze(CLI::App& app) {
  auto* sub = app.add_subcommand("analyze",
                                 "track facial features with snakes, estimate muscle contractions, animate the model (Fig. 7)");
  struct Args {
    SceneArgs scene;
    std::string input, contours, out, camera, response;
    bool auto_init = false, draw = false, no_panels = false;
    int max_frames = 0, refine = 2, panel_every = 1;
    double coarse = 0, tolerance = kAnalyzeSnakeTolerance, sparsity = 0.04;
    std::string drive = "model";
    std::string detector = "landmarks";
    double prior_stiffness = 0.1, min_confidence = 0.5;
  };
  auto a = std::make_shared<Args>();
  a->scene.add(sub);
  sub->add_option("INPUT", a->input, "video file, image folder, or a synth-video directory")->required();
  auto* c1 = sub->add_option("--contours", a->contours, "initial contours (JSON, as initial_contours.json)");
  auto* c2 = sub->add_flag("--auto-init", a->auto_init, "initial contours: the model's projected features (synth-video input) or, for other footage, from the face detector (--detector)");
  auto* c3 = sub->add_flag("--draw", a->draw, "draw the initial contours with the mouse on the first frame");
  c1->excludes(c2)->excludes(c3);
  c2->excludes(c3);
  sub->add_option("-o,--output", a->out, "output directory")->required();
  sub->add_option("--camera", a->camera, "camera.json of the sequence (default: INPUT/camera.json if present)");
  sub->add_option("--response", a->response, "cache file for the model's feature response (read if valid, else written)");
  sub->add_option("--max-frames", a->max_frames, "analyse at most this many frames (0 = all)")->capture_default_str();
  sub->add_option("--refine", a->refine, "settle-and-solve rounds per frame of both estimators (0 = response table only)")
      ->capture_default_str();
  sub->add_option("--sparsity", a->sparsity, "model estimator: L1 weight per contraction (fraction of its range)")
      ->capture_default_str();
  sub->add_option("--coarse", a->coarse, "snakes: a first pass on a Gaussian potential of this width (px), 0 = off")
      ->capture_default_str();
  sub->add_option("--tolerance", a->tolerance, "snakes: converged when no node moves more than this (px) in a step")
      ->capture_default_str();
  sub->add_option("--drive", a->drive, "which estimate drives the rendered model: model | rules")->capture_default_str();
  sub->add_flag("--no-panels", a->no_panels, "skip the Fig. 7-style panels and the rendered model");
  sub->add_option("--panel-every", a->panel_every, "write a panel every N frames")->capture_default_str();
  sub->add_option("--detector", a->detector,
                  "footage with --auto-init: landmarks (dlib's 68 points on every frame, contours held to them) | haar "
                  "(OpenCV's face box on frame 0, the paper's make-up contours)")
      ->capture_default_str();
  sub->add_option("--landmark-stiffness", a->prior_stiffness,
                  "landmarks: spring from each snake node to the detector's outline, per px (0 = free snakes)")
      ->capture_default_str();
  sub->add_option("--min-confidence", a->min_confidence, "frames whose tracking confidence is below this are flagged (0..1)")
      ->capture_default_str();
  return [a] {
    const auto t_start = std::chrono::steady_clock::now();
    // the estimators' products are small (about 1,000 x 30): Eigen's OpenMP GEMM only adds
    // thread hand-offs, which on a busy 2-core machine cost more than the products
    Eigen::setNbThreads(1);
    if (!a->auto_init && !a->draw && a->contours.empty())
      throw UsageError{"analyze: give the initial contours: --contours FILE, --auto-init or --draw"};
    if (a->refine < 0 || a->refine > 10) throw UsageError{"--refine must lie in 0..10"};
    if (a->max_frames < 0) throw UsageError{"--max-frames must be >= 0"};
    if (a->panel_every < 1) throw UsageError{"--panel-every must be >= 1"};
    if (a->drive != "model" && a->drive != "rules") throw UsageError{"--drive '" + a->drive + "': expected model or rules"};
    if (!(a->sparsity >= 0 && a->sparsity < 1)) throw UsageError{"--sparsity must lie in [0, 1)"};
    if (a->detector != "landmarks" && a->detector != "haar")
      throw UsageError{"--detector '" + a->detector + "': expected landmarks or haar"};
    if (!(a->prior_stiffness >= 0 && a->prior_stiffness <= 100)) throw UsageError{"--landmark-stiffness must lie in 0..100"};
    if (!(a->min_confidence >= 0 && a->min_confidence <= 1)) throw UsageError{"--min-confidence must lie in 0..1"};
    if (!a->response.empty())
      if (Status s = check_response_cache_path(a->response); !s) throw UsageError{"--response " + s.message};
    // the small input files before the frames: a bad contour or camera file fails before any work
    std::vector<FeatureContour> initial;
    if (!a->contours.empty())
      if (Status s = read_contours_json(a->contours, &initial); !s) throw UsageError{s.message};
    CameraFile cam;
    bool known_camera = false;
    if (!a->camera.empty()) {
      if (Status s = read_camera_json(a->camera, &cam); !s) throw UsageError{s.message};
      known_camera = true;
    }
    // then the frames: an unreadable or empty input, or a change of size, fails before any output
    std::vector<cv::Mat> frames;
    double fps = 25;
    std::string frame_dir;
    if (Status s = read_frames(a->input, a->max_frames, &frames, &fps, &frame_dir); !s) throw UsageError{s.message};
    const int width = frames[0].cols, height = frames[0].rows;
    if (width < 16 || height < 16) throw UsageError{a->input + ": frames of " + std::to_string(width) + "x" + std::to_string(height) + " are too small"};
    const fs::path input_dir = fs::is_directory(a->input) ? fs::path(a->input) : fs::path();
    // the camera of a synthetic sequence (exact), or a frontal guess registered to the first frame
    std::string camera_path = a->camera;
    if (camera_path.empty() && !input_dir.empty() && fs::exists(input_dir / "camera.json")) camera_path = (input_dir / "camera.json").string();
    if (!camera_path.empty()) {
      if (a->camera.empty())
        if (Status s = read_camera_json(camera_path, &cam); !s) throw UsageError{s.message};
      if (cam.view.width != width || cam.view.height != height)
        throw UsageError{camera_path + ": made for " + std::to_string(cam.view.width) + "x" + std::to_string(cam.view.height) +
                         " frames, the input is " + std::to_string(width) + "x" + std::to_string(height)};
      known_camera = true;
    }
    // initial contours (a --contours file was read above)
    if (a->contours.empty() && a->draw) {
      initial = draw_contours_with_mouse(frames[0]);
    }
    if (!a->auto_init)
      if (Status s = validate_contours(initial, width, height); !s)
        throw UsageError{(a->contours.empty() ? std::string("--draw") : a->contours) + ": " + s.message};
    StagedDirectory out(a->out);
    // the model: world, make-up, then the pipeline framed on frame 0 with its feature response
    World w;
    Makeup mk;
    load_face_world(a->scene, &w, &mk);
    AnalysisOptions ao;
    ao.auto_init = a->auto_init;
    ao.initial = initial;
    if (known_camera) ao.camera = cam;
    ao.camera_source = camera_path;
    ao.detector = a->detector;
    ao.prior_stiffness = a->prior_stiffness;
    ao.min_confidence = a->min_confidence;
    ao.sparsity = a->sparsity;
    ao.coarse = a->coarse;
    ao.tolerance = a->tolerance;
    ao.refine = a->refine;
    ao.response_cache = a->response;
    std::unique_ptr<AnalysisPipeline> pipeline;
    {
      Progress p("model response");
      pipeline = std::make_unique<AnalysisPipeline>(w, mk, frames[0], ao, std::cout, [&](int d, int t) { p.update(d, t); });
    }
    cam = pipeline->camera();
    initial = pipeline->initial_contours();
    const bool landmark_mode = pipeline->landmark_mode();
    const bool rules_on = pipeline->rules_on();
    const std::vector<EstimatorParameter>& params = pipeline->parameters();
    const EstimatorOptions& eo = pipeline->estimator_options();
    const FeatureTracker& tracker = pipeline->tracker();
    const ModelEstimator& model_est = pipeline->model_estimator();
    const RuleEstimator& rule_est = pipeline->rule_estimator();
    const LandmarkInit& li = pipeline->landmark_init();
    std::unique_ptr<AnalysisRenderer> renderer;
    std::unique_ptr<VideoSink> video;
    if (!a->no_panels) renderer = std::make_unique<AnalysisRenderer>(w, nullptr, cam.view, 2);
    // outputs per frame
    const std::vector<std::string> header = param_header(w);
    CsvTable csv_model, csv_rules;
    for (CsvTable* t : {&csv_model, &csv_rules}) {
      t->header = {"frame"};
      for (const std::string& h : header) t->header.push_back(h);
      for (const char* h : {"head_tx_px", "head_ty_px", "head_roll_deg", "head_scale", "rms_residual_px", "confidence", "flagged"})
        t->header.push_back(h);
    }
    json contours_frames = json::array();
    using Timing = FrameTiming;
    std::vector<Timing> timing;
    std::vector<int> iterations;
    int unconverged = 0, flagged = 0;
    SimState drive_state = make_rest_state(w.model);
    const int scale = std::max(1, 384 / std::max(width, height));
    Progress progress("analyze");
    for (std::size_t k = 0; k < frames.size(); ++k) {
      FrameAnalysis fa_k = pipeline->next(frames[k]);
      Timing& tm = fa_k.timing;
      iterations.push_back(fa_k.iterations);
      if (!fa_k.converged) ++unconverged;
      const std::vector<FeatureContour>& cs = fa_k.contours;
      const ContractionEstimate& em = fa_k.model;
      const ContractionEstimate& er = fa_k.rules;
      const FrameConfidence& conf = fa_k.confidence;
      const bool flag = fa_k.flagged;
      if (flag) ++flagged;
      for (auto [t, e] : {std::pair{&csv_model, &em}, std::pair{&csv_rules, &er}}) {
        std::vector<double> row = {static_cast<double>(k)};
        for (Real v : e->values) row.push_back(v);
        row.push_back(e->head.tx);
        row.push_back(e->head.ty);
        row.push_back(e->head.roll_deg);
        row.push_back(e->head.scale);
        row.push_back(e->rms_residual);
        row.push_back(conf.value);
        row.push_back(flag ? 1 : 0);
        t->rows.push_back(row);
      }
      contours_frames.push_back({{"frame", k}, {"contours", json::parse(contours_json(cs, -1))["contours"]}});
      // the Fig. 7 panel: frame + contours | potential + contours | the model driven by the estimate
      if (renderer && static_cast<int>(k) % a->panel_every == 0) {
        const auto t0 = std::chrono::steady_clock::now();
        const ContractionEstimate& drive = a->drive == "model" ? em : er;
        const Controls ctl = pipeline->model_refiner().controls_of(drive.values);
        if (const StaticSettleSummary ss = settle_static(w, ctl, &drive_state); !ss.converged)
          std::cerr << "physface: frame " << k << ": the driven model did not fully settle (residual " << ss.max_force << ")\n";
        Image model_img;
        if (Status s = renderer->draw(drive_state, ctl, false, scale, &model_img); !s) throw UsageError{s.message};
        cv::Mat fa = grey_to_bgr(frames[k], scale), fb = grey_to_bgr(potential_grey(tracker.potential()), scale);
        draw_contours(&fa, cs, scale, flag ? cv::Scalar(0, 200, 255) : cv::Scalar(0, 0, 255));
        if (flag)
          cv::putText(fa, "low confidence " + std::to_string(conf.value).substr(0, 4), cv::Point(6 * scale, 16 * scale),
                      cv::FONT_HERSHEY_SIMPLEX, 0.45 * scale, cv::Scalar(0, 200, 255), std::max(1, scale / 2));
        draw_contours(&fb, cs, scale, cv::Scalar(0, 0, 255));
        std::ostringstream cap;
        cap << "(c) model, " << a->drive << " estimate";
        const Image sheet = compose_contact_sheet({bgr_to_image(fa), bgr_to_image(fb), model_img},
                                                  {"(a) frame " + std::to_string(k) + " + snakes", "(b) potential -P + snakes", cap.str()}, 3);
        char name[40];
        std::snprintf(name, sizeof name, "panels/panel_%06d.png", static_cast<int>(k));
        if (Status s = write_png(out.path(name), sheet); !s) throw UsageError{s.message};
        if (!video) {
          Status s;
          video = VideoSink::open(out.path("panels.mp4"), fps / a->panel_every, sheet.width, sheet.height, &s);
          if (!video) throw UsageError{s.message};
        }
        if (Status s = video->write(sheet); !s) throw UsageError{s.message};
        tm.render = since(t0);
      }
      timing.push_back(tm);
      std::ostringstream note;
      note << "frame " << k;
      progress.update(static_cast<int>(k) + 1, static_cast<int>(frames.size()), note.str());
    }
    progress.finish();
    if (2 * flagged > static_cast<int>(frames.size())) {
      std::cerr << "physface: analyze: tracking lost in " << flagged << " of " << frames.size()
                << " frames (confidence below " << a->min_confidence << "); nothing written\n";
      return 3;
    }
    if (video)
      if (Status s = video->close(); !s) throw UsageError{s.message};
    // tables
    if (Status s = write_text_file(out.path("contractions_model.csv"), csv_text(csv_model)); !s) throw UsageError{s.message};
    if (rules_on)
      if (Status s = write_text_file(out.path("contractions_rules.csv"), csv_text(csv_rules)); !s) throw UsageError{s.message};
    if (Status s = write_text_file(out.path("contours.json"), json{{"frames", contours_frames}}.dump() + "\n"); !s)
      throw UsageError{s.message};
    if (Status s = write_text_file(out.path("initial_contours.json"), contours_json(initial)); !s) throw UsageError{s.message};
    // timing
    const double n = static_cast<double>(frames.size());
    Timing sum;
    for (const Timing& t : timing) {
      sum.landmarks += t.landmarks;
      sum.potential += t.potential;
      sum.snakes += t.snakes;
      sum.model += t.model;
      sum.rules += t.rules;
      sum.refine += t.refine;
      sum.render += t.render;
    }
    const double track_fps = n / std::max(sum.landmarks + sum.potential + sum.snakes, 1e-9);
    const double table_fps = n / std::max(sum.landmarks + sum.potential + sum.snakes + sum.model + sum.rules, 1e-9);
    const double full_fps = n / std::max(sum.landmarks + sum.potential + sum.snakes + sum.model + sum.rules + sum.refine, 1e-9);
    {
      std::vector<Series> ser(4);
      ser[0] = {"potential", {}, cv::Scalar(120, 120, 120)};
      ser[1] = {"snakes", {}, cv::Scalar(0, 0, 200)};
      ser[2] = {"estimators", {}, cv::Scalar(200, 0, 0)};
      ser[3] = {"refine", {}, cv::Scalar(0, 150, 0)};
      double top = 1;
      for (const Timing& t : timing) {
        ser[0].y.push_back(1e3 * t.potential);
        ser[1].y.push_back(1e3 * t.snakes);
        ser[2].y.push_back(1e3 * (t.model + t.rules));
        ser[3].y.push_back(1e3 * t.refine);
        top = std::max({top, 1e3 * t.snakes, 1e3 * (t.model + t.rules), 1e3 * t.refine});
      }
      std::ostringstream title;
      title << "ms per frame; tracking " << std::fixed << std::setprecision(1) << track_fps << " fps, + estimators "
            << table_fps << " fps";
      if (Status s = write_bgr_png(out.path("timing.png"), plot_panel(title.str(), ser, 0, top, 560, 240)); !s)
        throw UsageError{s.message};
    }
    // accuracy against the truth of a synthetic sequence
    std::vector<Accuracy> accuracy;
    const fs::path truth_path = input_dir.empty() ? fs::path() : input_dir / "truth.csv";
    if (!truth_path.empty() && fs::exists(truth_path)) {
      CsvTable truth;
      if (Status s = read_csv(truth_path.string(), &truth); !s) throw UsageError{s.message};
      const std::vector<std::string> ruled = rule_est.estimated();
      std::vector<cv::Mat> plots;
      for (std::size_t p = 0; p < header.size(); ++p) {
        const auto col = std::find(truth.header.begin(), truth.header.end(), header[p]);
        if (col == truth.header.end()) continue;
        const std::size_t tc = static_cast<std::size_t>(col - truth.header.begin());
        std::vector<Real> tv, mv, rv;
        for (std::size_t k = 0; k < frames.size() && k < truth.rows.size(); ++k) {
          tv.push_back(truth.rows[k][tc]);
          mv.push_back(csv_model.rows[k][p + 1]);
          rv.push_back(csv_rules.rows[k][p + 1]);
        }
        double tmax = 0, mmax = 0, rmax = 0;
        for (std::size_t i = 0; i < tv.size(); ++i) {
          tmax = std::max(tmax, std::abs(tv[i]));
          mmax = std::max(mmax, std::abs(mv[i]));
          rmax = std::max(rmax, std::abs(rv[i]));
        }
        const bool in_rules = std::find(ruled.begin(), ruled.end(), header[p]) != ruled.end();
        auto add = [&](const std::string& est, const std::vector<Real>& e) {
          Accuracy acc{est, header[p], rms_error(e, tv), pearson_r(e, tv), 0, tmax,
                       est != "model" || p >= model_est.free().size() || model_est.free()[p]};
          for (std::size_t i = 0; i < tv.size(); ++i) acc.max_abs = std::max(acc.max_abs, std::abs(e[i] - tv[i]));
          accuracy.push_back(acc);
        };
        add("model", mv);
        if (in_rules) add("rules", rv);
        const double range = params[p].upper - params[p].lower;
        if (tmax > 0.02 * range || mmax > 0.05 * range || (in_rules && rmax > 0.05 * range)) {
          std::vector<Series> ser = {{"truth", tv, cv::Scalar(0, 0, 0)}, {"model", mv, cv::Scalar(200, 80, 0)}};
          if (in_rules) ser.push_back({"rules", rv, cv::Scalar(0, 0, 220), true});
          plots.push_back(plot_panel(header[p], ser, std::min(0.0, params[p].lower),
                                     std::max({tmax, mmax, in_rules ? rmax : 0.0, 0.05 * range}) * 1.1));
        }
      }
      std::ostringstream acc_text;
      acc_text << "estimator,parameter,rms,pearson_r,max_abs_error,truth_max\n";
      for (const Accuracy& x : accuracy)
        acc_text << x.estimator << "," << x.param << "," << x.rms << "," << (std::isfinite(x.r) ? std::to_string(x.r) : "")
                 << "," << x.max_abs << "," << x.truth_max << "\n";
      if (Status s = write_text_file(out.path("accuracy.csv"), acc_text.str()); !s) throw UsageError{s.message};
      if (!plots.empty())
        if (Status s = write_bgr_png(out.path("accuracy.png"), tile_plots(plots, 3)); !s) throw UsageError{s.message};
    }
    // summary
    json summary{{"input", a->input},
                 {"frames", frames.size()},
                 {"size", {width, height}},
                 {"camera", known_camera ? "known (" + camera_path + ")" : "frontal guess, registered to frame 0"},
                 {"features", landmark_mode ? "landmarks (dlib 68-point predictor)" : "make-up contours"},
                 {"flagged_frames", flagged},
                 {"head_centre_px", {model_est.response().head_centre.x(), model_est.response().head_centre.y()}},
                 {"min_confidence", a->min_confidence},
                 {"contours", json::array()},
                 {"snake_iterations_mean", std::accumulate(iterations.begin(), iterations.end(), 0.0) / n},
                 {"snake_iterations_max", *std::max_element(iterations.begin(), iterations.end())},
                 {"unconverged_frames", unconverged},
                 {"fps_tracking", track_fps},
                 {"fps_tracking_and_estimators", table_fps},
                 {"fps_with_refinement", full_fps},
                 {"seconds",
                  {{"response", pipeline->response_seconds()},
                   {"response_cached", pipeline->response_cached()},
                   {"landmarks", sum.landmarks},
                   {"potential", sum.potential},
                   {"snakes", sum.snakes},
                   {"model_estimator", sum.model},
                   {"rule_estimator", sum.rules},
                   {"refinement", sum.refine},
                   {"panels", sum.render},
                   {"total", since(t_start)}}},
                 {"snake_factorizations", tracker.snakes().n_factorizations},
                 {"refinement_settles", pipeline->refinement_settles()},
                 {"rules_estimate", rule_est.estimated()},
                 {"unidentifiable", model_est.unidentifiable()},
                 {"not_estimated", eo.model_held}};
    if (landmark_mode) {
      summary["landmarks"] = {{"detector_missed_frames", pipeline->detector_missed()},
                              {"prior_stiffness", a->prior_stiffness},
                              {"largest_prior_distance_px", pipeline->worst_prior_px()},
                              {"frame0_score", li.frame.score},
                              {"model_framing_residual_px", li.residual_px}};
    }
    for (const FeatureContour& c : tracker.contours())
      summary["contours"].push_back({{"name", c.name}, {"closed", c.closed}, {"nodes", c.points.cols()}});
    if (!accuracy.empty()) {
      json acc = json::array();
      for (const Accuracy& x : accuracy)
        acc.push_back({{"estimator", x.estimator},
                       {"parameter", x.param},
                       {"rms", x.rms},
                       {"pearson_r", std::isfinite(x.r) ? json(x.r) : json(nullptr)},
                       {"max_abs_error", x.max_abs},
                       {"truth_max", x.truth_max},
                       {"estimated", x.estimated}});
      summary["accuracy"] = acc;
    }
    if (Status s = write_text_file(out.path("summary.json"), summary.dump(1) + "\n"); !s) throw UsageError{s.message};
    out.commit();
    // the report
    std::cout << "analysed " << frames.size() << " frames of " << width << "x" << height << " (" << tracker.snakes().n_nodes()
              << " snake nodes in " << initial.size() << " contours) into " << out.final_dir() << "\n"
              << std::fixed << std::setprecision(1) << "  tracking " << track_fps << " frames/s, with both estimators "
              << table_fps << " frames/s, with " << a->refine << " refinement rounds " << full_fps << " frames/s; "
              << unconverged << " frames with unconverged snakes; " << flagged << " flagged below confidence "
              << a->min_confidence << "\n";
    if (landmark_mode)
      std::cout << "  landmarks: detector missed " << pipeline->detector_missed() << " frames; snakes within " << std::setprecision(2)
                << pipeline->worst_prior_px() << " px of the landmark outlines; rules estimator not applicable (it reads the "
                << "paper's make-up contours)\n";
    if (const std::vector<std::string> blind = model_est.unidentifiable(); !blind.empty()) {
      std::cout << "  not identifiable from the tracked contours (held at 0 by the model estimator):";
      for (std::size_t k = 0; k < blind.size(); ++k) std::cout << (k ? ", " : " ") << blind[k];
      std::cout << "\n";
    }
    if (!eo.model_held.empty()) {
      std::cout << "  not estimated (no expression of the FACS table uses them; held at 0):";
      for (std::size_t k = 0; k < eo.model_held.size(); ++k) std::cout << (k ? ", " : " ") << eo.model_held[k];
      std::cout << "\n";
    }
    if (!accuracy.empty()) {
      std::cout << "  accuracy against " << truth_path.string() << " (parameters that move or are estimated to):\n";
      std::cout << "    estimator  parameter                          rms      r     max|e|\n";
      for (const Accuracy& x : accuracy) {
        if (x.truth_max < 1e-9 && x.max_abs < 0.02) continue;
        std::cout << "    " << std::left << std::setw(10) << x.estimator << " " << std::setw(34) << x.param << std::right
                  << std::setprecision(3) << std::setw(6) << x.rms << " " << std::setw(6)
                  << (std::isfinite(x.r) ? x.r : std::nan("")) << " " << std::setw(7) << x.max_abs
                  << (x.estimated ? "" : "  (held at 0)") << "\n";
      }
    }
    return 0;
  };
}

}  // namespace physface
