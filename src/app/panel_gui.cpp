// The desktop panel. One GUI thread owns the ControlPanel: every UI tick runs the script lines
// that are due, advances the live simulation by one bounded batch (steps_per_frame steps, the
// paper's "rendering occurs every 5 time steps"), draws the live state with FaceView and shows
// it, then lets HighGUI handle events (trackbar callbacks, keys, mouse) for the rest of the
// frame period. Stills and meshes settle from rest in a worker thread with its own FaceView
// (a Renderer per thread), so settling never blocks the window.
#include "app/panel_gui.h"
#include "app/qt_key_tap.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <iomanip>
#include <iostream>
#include <memory>
#include <mutex>
#include <numeric>
#include <sstream>
#include <thread>

#include <opencv2/highgui.hpp>
#include <opencv2/imgproc.hpp>

namespace physface {

namespace {

using Clock = std::chrono::steady_clock;

constexpr const char* kFaceWindow = "physface panel";
constexpr const char* kControlsWindow = "physface controls";
constexpr int kControlsWidth = 640;
constexpr int kStatusHeight = 62;

double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

std::string fixed(double v, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

std::string sci(double v) {
  std::ostringstream s;
  s << std::scientific << std::setprecision(1) << v;
  return s.str();
}

// Saves run here: settle from rest, draw with this thread's own FaceView, write.
class SaveWorker {
 public:
  SaveWorker(const World& world, const ViewArgs& view) : world_(world), view_(view) {
    thread_ = std::thread([this] { loop(); });
  }
  ~SaveWorker() { stop(); }

  void submit(SaveJob job) {
    std::lock_guard<std::mutex> lock(mutex_);
    jobs_.push_back(std::move(job));
    ++pending_;
    cv_.notify_one();
  }
  std::vector<PanelReply> take_results() {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<PanelReply> out(results_.begin(), results_.end());
    results_.clear();
    return out;
  }
  int pending() const { return pending_.load(); }
  void stop() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stopping_ = true;
      cv_.notify_one();
    }
    if (thread_.joinable()) thread_.join();
  }

 private:
  void loop() {
    std::unique_ptr<FaceView> face;
    std::string face_error;
    Saver saver(world_, [&](const SimState& s, const Controls& c, const std::string& view, Image* out) {
      if (!face && face_error.empty()) {
        try {
          face = std::make_unique<FaceView>(world_, view_);
        } catch (const UsageError& e) {
          face_error = e.message;
        }
      }
      if (!face) return Status::error(face_error);
      if (Status st = face->set_view(view); !st) return st;
      return face->draw(s, c, out);
    });
    for (;;) {
      SaveJob job;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        cv_.wait(lock, [&] { return stopping_ || !jobs_.empty(); });
        if (jobs_.empty()) return;  // stopping with nothing left to write
        job = std::move(jobs_.front());
        jobs_.pop_front();
      }
      PanelReply r = saver.run(job);
      std::lock_guard<std::mutex> lock(mutex_);
      results_.push_back(std::move(r));
      --pending_;
    }
  }

  const World& world_;
  ViewArgs view_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<SaveJob> jobs_;
  std::deque<PanelReply> results_;
  std::atomic<int> pending_{0};
  bool stopping_ = false;
  std::thread thread_;
};

// Lines typed into standard input while the window runs (--script -). The reader thread shares
// its queue through a shared_ptr, so it may outlive the window (it can stay blocked in read()).
class StdinLines {
 public:
  StdinLines() : shared_(std::make_shared<Shared>()) {
    std::thread([shared = shared_] {
      std::string line;
      bool too_long = false;
      while (read_bounded_line(std::cin, &line, 4096, &too_long)) {
        std::lock_guard<std::mutex> lock(shared->mutex);
        shared->lines.push_back(too_long ? std::string("# (a line over 4096 characters was ignored)") : line);
      }
    }).detach();
  }
  bool next(std::string* line) {
    std::lock_guard<std::mutex> lock(shared_->mutex);
    if (shared_->lines.empty()) return false;
    *line = std::move(shared_->lines.front());
    shared_->lines.pop_front();
    return true;
  }

 private:
  struct Shared {
    std::mutex mutex;
    std::deque<std::string> lines;
  };
  std::shared_ptr<Shared> shared_;
};

struct Button {
  std::string label;
  std::string command;
  cv::Rect rect;
};

class PanelWindow {
 public:
  PanelWindow(const World& world, ControlPanel& panel, const GuiOptions& opt)
      : world_(world), panel_(panel), opt_(opt), worker_(world, opt.stills) {
    ViewArgs live = opt.stills;
    live.supersample = opt.live_supersample;
    live.view = panel.view();
    live_ = std::make_unique<FaceView>(world, live);
    if (opt.script_from_stdin) stdin_ = std::make_unique<StdinLines>();
    if (!opt.latency_log.empty()) latency_log_ = std::fopen(opt.latency_log.c_str(), "w");
  }
  ~PanelWindow() {
    if (latency_log_) std::fclose(latency_log_);
  }
  PanelWindow(const PanelWindow&) = delete;
  PanelWindow& operator=(const PanelWindow&) = delete;

  int run();

 private:
  struct SliderCtx {
    PanelWindow* self;
    int kind;   // 0 muscle, 1 jaw, 2 emphasis
    int index;  // muscle index
  };
  static void on_trackbar(int pos, void* data) {
    auto* c = static_cast<SliderCtx*>(data);
    c->self->slider_moved(c->kind, c->index, pos);
  }
  static void on_face_mouse(int event, int x, int y, int flags, void* data) {
    static_cast<PanelWindow*>(data)->face_mouse(event, x, y, flags);
  }
  static void on_controls_mouse(int event, int x, int y, int, void* data) {
    auto* self = static_cast<PanelWindow*>(data);
    if (event != cv::EVENT_LBUTTONDOWN) return;
    for (const Button& b : self->buttons_)
      if (b.rect.contains(cv::Point(x, y))) {
        self->command(b.command, false);
        return;
      }
  }

  void build_windows();
  void layout_buttons();
  void draw_buttons();
  void sync_sliders();
  void slider_moved(int kind, int index, int pos);
  void face_mouse(int event, int x, int y, int flags);
  void handle_key(int key);
  void command(const std::string& line, bool scripted);
  void feed_script();
  void compose(const Image& face);
  void note(const std::string& text, bool error, bool echo = true);
  void mark_change() {
    // changes before the first frame is on screen measure the window's start-up, not the panel
    if (!shown_first_frame_) return;
    if (!change_pending_) {
      change_pending_ = true;
      change_time_ = Clock::now();
    }
  }

  const World& world_;
  ControlPanel& panel_;
  const GuiOptions& opt_;
  SaveWorker worker_;
  std::unique_ptr<FaceView> live_;
  std::unique_ptr<StdinLines> stdin_;
  std::deque<SliderCtx> slider_ctx_;
  std::vector<int> muscle_pos_;
  int jaw_pos_ = 0, emphasis_pos_ = 100;
  bool syncing_ = false;
  std::vector<Button> buttons_;
  cv::Mat canvas_, bar_;
  Image face_;
  bool have_face_ = false;
  std::size_t script_pos_ = 0;
  bool waiting_sync_ = false, quitting_ = false, help_ = false, window_closed_ = false;
  int failures_ = 0;
  std::uint64_t seen_view_ = 0;
  std::string message_;
  bool message_error_ = false;
  Clock::time_point message_time_;
  // mouse orbit
  bool dragging_ = false;
  cv::Point drag_from_;
  // latency: first change since the last frame, and the change the frame being shown carries
  bool shown_first_frame_ = false, change_pending_ = false, frame_carries_change_ = false;
  Clock::time_point change_time_, carried_time_;
  std::vector<double> latencies_ms_;
  std::FILE* latency_log_ = nullptr;
  // rates over the last second, for the status line
  Clock::time_point window_start_;
  int window_frames_ = 0;
  std::int64_t window_steps_ = 0;
  double fps_ = 0, steps_per_s_ = 0;
  Residual residual_;
};

void PanelWindow::note(const std::string& text, bool error, bool echo) {
  if (text.empty()) return;
  if (echo || error) (error ? std::cerr : std::cout) << text << "\n" << std::flush;
  const auto nl = text.find('\n');
  message_ = text.substr(0, nl);
  message_error_ = error;
  message_time_ = Clock::now();
}

void PanelWindow::command(const std::string& line, bool scripted) {
  const std::vector<std::string> words = split_words(line);
  if (scripted && !words.empty() && words[0][0] != '#') std::cout << "> " << printable(line, 200) << "\n";
  if (words.size() == 1 && words[0] == "sync") {
    waiting_sync_ = true;
    return;
  }
  const std::uint64_t before = panel_.control_version();
  // the symmetric button toggles
  const std::string effective =
      words.size() == 1 && words[0] == "symmetric" ? (panel_.symmetric() ? "symmetric off" : "symmetric on") : line;
  PanelReply r = panel_.execute(effective);
  if (!r.ok) ++failures_;
  if (panel_.control_version() != before) mark_change();
  for (SaveJob& job : panel_.take_jobs()) worker_.submit(std::move(job));
  if (r.quit) quitting_ = true;
  if (words.size() == 1 && (words[0] == "help" || words[0] == "h")) {
    help_ = !help_;  // the window shows the keys; the terminal gets the command list when scripted
    if (!scripted) return;
  }
  // slider moves are not echoed to the terminal (a drag makes dozens); scripts, saves and errors are
  note(r.text, !r.ok, scripted || r.quit || r.text.rfind("saving", 0) == 0);
  sync_sliders();
}

void PanelWindow::slider_moved(int kind, int index, int pos) {
  if (syncing_) return;
  std::string line;
  if (kind == 0) {
    if (muscle_pos_[index] == pos) return;
    muscle_pos_[index] = pos;
    line = "muscle " + world_.rig.names[index] + " " + std::to_string(pos) + "%";
  } else if (kind == 1) {
    if (jaw_pos_ == pos) return;
    jaw_pos_ = pos;
    line = "jaw " + std::to_string(pos);
  } else {
    if (emphasis_pos_ == pos) return;
    emphasis_pos_ = pos;
    line = "emphasis " + std::to_string(pos) + "%";
  }
  command(line, false);
}

void PanelWindow::sync_sliders() {
  syncing_ = true;
  const Controls& t = panel_.target();
  for (Index i = 0; i < world_.rig.n_muscles(); ++i) {
    const int want = static_cast<int>(std::lround(t.contraction[i] * 100));
    if (want != muscle_pos_[i]) {
      muscle_pos_[i] = want;
      cv::setTrackbarPos(world_.rig.names[i], kControlsWindow, want);
    }
  }
  if (world_.rig.jaw.enabled) {
    const int want = static_cast<int>(std::lround(t.jaw_deg));
    if (want != jaw_pos_) {
      jaw_pos_ = want;
      cv::setTrackbarPos("jaw (deg)", kControlsWindow, want);
    }
  }
  const int want_e = static_cast<int>(std::lround(panel_.emphasis() * 100));
  if (want_e != emphasis_pos_) {
    emphasis_pos_ = want_e;
    cv::setTrackbarPos("emphasis (%)", kControlsWindow, want_e);
  }
  syncing_ = false;
  draw_buttons();
}

void PanelWindow::face_mouse(int event, int x, int y, int flags) {
  if (event == cv::EVENT_LBUTTONDOWN) {
    dragging_ = true;
    drag_from_ = {x, y};
  } else if (event == cv::EVENT_LBUTTONUP) {
    dragging_ = false;
  } else if (event == cv::EVENT_MOUSEMOVE && dragging_ && (flags & cv::EVENT_FLAG_LBUTTON)) {
    const int dx = x - drag_from_.x, dy = y - drag_from_.y;
    // half a degree per pixel; whole degrees keep the view reproducible on the command line
    if (std::abs(dx) >= 2 || std::abs(dy) >= 2) {
      panel_.execute("orbit " + std::to_string(-dx / 2) + " " + std::to_string(dy / 2));
      drag_from_ = {x, y};
    }
  }
}

void PanelWindow::handle_key(int key) {
  const PanelKey k = panel_key(key);
  if (k == PanelKey::help) {
    help_ = !help_;
    return;
  }
  const std::string line = key_command(k, panel_);
  if (line.empty()) return;
  // orbiting is a view change, not a command to echo or count
  if (k == PanelKey::orbit_left || k == PanelKey::orbit_right || k == PanelKey::orbit_up || k == PanelKey::orbit_down)
    panel_.execute(line);
  else
    command(line, false);
}

void PanelWindow::layout_buttons() {
  buttons_.clear();
  std::vector<std::pair<std::string, std::string>> rows[3];
  for (const char* e : {"happiness", "sadness", "surprise", "anger", "fear", "disgust"})
    if (world_.facs.find_expression(e)) rows[0].push_back({e, std::string("expression ") + e});
  rows[0].push_back({"neutral", "neutral"});
  rows[1] = {{"pause", "toggle"}, {"reset", "reset"}, {"save still", "still"}, {"save mesh", "mesh"},
             {"snapshot", "snapshot"}, {"quit", "quit"}};
  rows[2] = {{"frontal", "view frontal"}, {"oblique", "view oblique"}, {"left", "orbit 10 0"},
             {"right", "orbit -10 0"}, {"up", "orbit 0 5"}, {"down", "orbit 0 -5"}, {"link L/R", "symmetric"},
             {"help", "help"}};
  const int pad = 6, h = 26;
  int y = pad;
  for (const auto& row : rows) {
    if (row.empty()) continue;
    const int n = static_cast<int>(row.size());
    const int w = (kControlsWidth - pad * (n + 1)) / n;
    for (int i = 0; i < n; ++i)
      buttons_.push_back({row[i].first, row[i].second, cv::Rect(pad + i * (w + pad), y, w, h)});
    y += h + pad;
  }
  bar_ = cv::Mat(y + 22, kControlsWidth, CV_8UC3);
}

void PanelWindow::draw_buttons() {
  bar_.setTo(cv::Scalar(48, 44, 40));
  for (const Button& b : buttons_) {
    std::string label = b.label;
    bool on = false;
    if (b.command == "toggle") label = panel_.paused() ? "resume" : "pause";
    if (b.command == "symmetric") on = panel_.symmetric();
    if (b.command == "expression " + panel_.active_expression()) on = true;
    if (b.command == "reset" && panel_.diverged()) on = true;
    const cv::Scalar fill = on ? cv::Scalar(60, 150, 210) : cv::Scalar(92, 86, 80);
    cv::rectangle(bar_, b.rect, fill, cv::FILLED);
    cv::rectangle(bar_, b.rect, cv::Scalar(150, 145, 140), 1);
    int base = 0;
    const cv::Size ts = cv::getTextSize(label, cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, &base);
    cv::putText(bar_, label, cv::Point(b.rect.x + (b.rect.width - ts.width) / 2, b.rect.y + (b.rect.height + ts.height) / 2),
                cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(245, 245, 245), 1, cv::LINE_AA);
  }
  std::string info = "sliders: contraction % (subject's left/right), jaw deg, emphasis %   saves: " + panel_.folder();
  if (info.size() > 95) info = info.substr(0, 92) + "...";
  cv::putText(bar_, info, cv::Point(6, bar_.rows - 7), cv::FONT_HERSHEY_SIMPLEX, 0.38, cv::Scalar(210, 210, 210), 1,
              cv::LINE_AA);
  cv::imshow(kControlsWindow, bar_);
}

void PanelWindow::build_windows() {
  cv::namedWindow(kFaceWindow, cv::WINDOW_AUTOSIZE | cv::WINDOW_GUI_NORMAL);
  cv::namedWindow(kControlsWindow, cv::WINDOW_AUTOSIZE | cv::WINDOW_GUI_NORMAL);
  install_qt_arrow_tap();  // Qt's image view and sliders would keep the arrow keys
  layout_buttons();
  draw_buttons();
  const JawSpec& jaw = world_.rig.jaw;
  if (jaw.enabled) {
    slider_ctx_.push_back({this, 1, 0});
    cv::createTrackbar("jaw (deg)", kControlsWindow, nullptr, static_cast<int>(std::floor(jaw.max_deg)), on_trackbar,
                       &slider_ctx_.back());
    if (jaw.min_deg != 0) cv::setTrackbarMin("jaw (deg)", kControlsWindow, static_cast<int>(std::ceil(jaw.min_deg)));
  }
  slider_ctx_.push_back({this, 2, 0});
  cv::createTrackbar("emphasis (%)", kControlsWindow, nullptr, 200, on_trackbar, &slider_ctx_.back());
  syncing_ = true;
  cv::setTrackbarPos("emphasis (%)", kControlsWindow, 100);
  syncing_ = false;
  muscle_pos_.assign(world_.rig.n_muscles(), 0);
  for (Index i = 0; i < world_.rig.n_muscles(); ++i) {
    slider_ctx_.push_back({this, 0, static_cast<int>(i)});
    cv::createTrackbar(world_.rig.names[i], kControlsWindow, nullptr, 100, on_trackbar, &slider_ctx_.back());
  }
  cv::setMouseCallback(kFaceWindow, on_face_mouse, this);
  cv::setMouseCallback(kControlsWindow, on_controls_mouse, this);
  const RenderOptions& ro = live_->options();
  cv::moveWindow(kFaceWindow, 0, 0);
  cv::moveWindow(kControlsWindow, ro.width + 8, 0);
  canvas_ = cv::Mat(ro.height + kStatusHeight, ro.width, CV_8UC3, cv::Scalar(30, 28, 26));
}

void PanelWindow::compose(const Image& face) {
  const int W = canvas_.cols, H = canvas_.rows - kStatusHeight;
  if (face.width == W && face.height == H) {
    const cv::Mat rgb(face.height, face.width, CV_8UC3, const_cast<std::uint8_t*>(face.rgb.data()));
    cv::Mat top = canvas_(cv::Rect(0, 0, W, H));
    cv::cvtColor(rgb, top, cv::COLOR_RGB2BGR);
  }
  cv::Mat strip = canvas_(cv::Rect(0, H, W, kStatusHeight));
  strip.setTo(cv::Scalar(30, 28, 26));
  const double scale = 0.42;
  const cv::Scalar grey(225, 225, 225);
  std::string state = panel_.diverged() ? "DIVERGED" : panel_.paused() ? "paused" : "running";
  if (quitting_) state = "quitting";
  const EquilibriumOptions& eq = world_.scene.equilibrium;
  const bool settled = panel_.quasi_static()
                           ? panel_.live_settled()
                           : residual_.max_force <= eq.tol_force && residual_.max_speed <= eq.tol_speed &&
                                 panel_.applied().contraction == panel_.target().contraction &&
                                 panel_.applied().jaw_deg == panel_.target().jaw_deg;
  // quasi-static: the pose is solved, not simulated in time; the rate is of solver iterations
  const std::string l1 = (panel_.quasi_static() ? "quasi-static    " + fixed(steps_per_s_, 0) + " iterations/s    "
                                                : "t " + fixed(panel_.state().t, 2) + " s    " + fixed(steps_per_s_, 0) + " steps/s    ") +
                         fixed(fps_, 1) + " frames/s    " + state;
  std::string l2 = "residual force " + sci(residual_.max_force) + ", speed " + sci(residual_.max_speed) +
                   (panel_.diverged() ? "" : settled ? "  (settled)" : "  (settling)") + "    view " + panel_.view();
  std::string l3;
  if (!panel_.active_expression().empty())
    l3 += panel_.active_expression() + " x" + fixed(panel_.emphasis(), 2) + " | ";
  if (worker_.pending() > 0) l3 += "saving " + std::to_string(worker_.pending()) + "... | ";
  const bool fresh = !message_.empty() && ms_since(message_time_) < 8000;
  l3 += fresh ? message_ : "h: help";
  // keep each line inside the window
  auto fit = [&](std::string t) {
    int base = 0;
    while (t.size() > 4 && cv::getTextSize(t, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &base).width > W - 10)
      t = t.substr(0, t.size() - 4) + "...";
    return t;
  };
  cv::putText(strip, fit(l1), cv::Point(6, 17), cv::FONT_HERSHEY_SIMPLEX, scale, grey, 1, cv::LINE_AA);
  cv::putText(strip, fit(l2), cv::Point(6, 36), cv::FONT_HERSHEY_SIMPLEX, scale, grey, 1, cv::LINE_AA);
  cv::putText(strip, fit(l3), cv::Point(6, 55), cv::FONT_HERSHEY_SIMPLEX, scale,
              fresh && message_error_ ? cv::Scalar(90, 90, 255) : grey, 1, cv::LINE_AA);
  cv::Mat top = canvas_(cv::Rect(0, 0, W, H));
  auto box = [&](const std::vector<std::string>& lines, const cv::Scalar& bg, int y0) {
    const int lh = 18;
    cv::Mat roi = top(cv::Rect(8, y0, W - 16, std::min(H - y0 - 8, lh * static_cast<int>(lines.size()) + 12)));
    cv::Mat shade(roi.size(), roi.type(), bg);
    cv::addWeighted(roi, 0.25, shade, 0.75, 0, roi);
    for (std::size_t i = 0; i < lines.size(); ++i)
      cv::putText(roi, lines[i], cv::Point(8, 18 + lh * static_cast<int>(i)), cv::FONT_HERSHEY_SIMPLEX, scale,
                  cv::Scalar(250, 250, 250), 1, cv::LINE_AA);
  };
  if (panel_.diverged()) {
    // wrap the watchdog message to the image width
    std::vector<std::string> lines{"The simulation diverged (watchdog):"};
    std::string cur;
    for (const std::string& word : split_words(panel_.divergence())) {
      int base = 0;
      if (!cur.empty() && cv::getTextSize(cur + " " + word, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &base).width > W - 40) {
        lines.push_back(cur);
        cur.clear();
      }
      cur += (cur.empty() ? "" : " ") + word;
    }
    if (!cur.empty()) lines.push_back(cur);
    lines.push_back("Press r or click reset to start again from rest.");
    box(lines, cv::Scalar(30, 30, 150), 8);
  } else if (help_) {
    box({"keys", "  1..6  happiness sadness surprise anger fear disgust", "  n or 0  neutral     +/-  emphasis",
         "  space  pause / resume    r  reset to rest", "  s  save still (settled, as physface render)",
         "  m  save mesh (as physface equilibrium)   c  snapshot", "  f / o  frontal / oblique view",
         "  a d w x or arrows, or drag  orbit", "  l  symmetric left/right    h  this help    q  quit",
         "  buttons and sliders: the controls window"},
        cv::Scalar(40, 40, 40), 8);
  }
  cv::imshow(kFaceWindow, canvas_);
}

void PanelWindow::feed_script() {
  int budget = 200;  // lines per tick, so a long script of settings cannot stall the window
  while (budget-- > 0 && !quitting_ && !waiting_sync_ && panel_.pending_frames() == 0) {
    std::string line;
    if (script_pos_ < opt_.script.size()) line = opt_.script[script_pos_++];
    else if (!stdin_ || !stdin_->next(&line)) return;
    command(line, true);
  }
}

int PanelWindow::run() {
  build_windows();
  const auto t_start = Clock::now();
  window_start_ = t_start;
  std::int64_t total_frames = 0, total_steps = 0;
  double sim_ms = 0, draw_ms = 0, longest_gap_ms = 0;
  Clock::time_point last_shown;
  const double period_ms = opt_.max_fps > 0 ? 1000.0 / opt_.max_fps : 0;
  bool need_draw = true;
  for (;;) {
    const auto tick = Clock::now();
    for (const PanelReply& r : worker_.take_results()) {
      if (!r.ok) ++failures_;
      note(r.text, !r.ok);
    }
    if (waiting_sync_ && worker_.pending() == 0) waiting_sync_ = false;
    feed_script();
    if (quitting_ && worker_.pending() == 0) break;
    if (opt_.quit_after > 0 && ms_since(t_start) > opt_.quit_after * 1000 && !quitting_) {
      note("quit after " + fixed(opt_.quit_after, 1) + " s (--quit-after)", false);
      quitting_ = true;
    }
    // simulate one batch
    if (change_pending_ && !panel_.paused() && !panel_.diverged()) {
      frame_carries_change_ = true;
      carried_time_ = change_time_;
      change_pending_ = false;
    }
    const auto ts = Clock::now();
    const bool was_diverged = panel_.diverged();
    const int steps = panel_.advance();
    if (steps > 0) residual_ = panel_.live_residual();
    sim_ms += ms_since(ts);
    total_steps += steps;
    window_steps_ += steps;
    if (panel_.diverged() && !was_diverged) {
      note(panel_.divergence(), true);
      draw_buttons();
    }
    if (panel_.view_version() != seen_view_) {
      seen_view_ = panel_.view_version();
      if (Status s = live_->set_view(panel_.view()); !s) note(s.message, true);
      need_draw = true;
    }
    if (window_closed_) {
      // the window is gone: no more frames (imshow would open it again) while the saves finish
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      continue;
    }
    // draw when the state moved (or the view or overlay changed); a paused panel only refreshes text
    const auto td = Clock::now();
    if (steps > 0 || need_draw || !have_face_) {
      if (panel_.diverged() && have_face_) {
        // keep the last good picture under the message
      } else if (Status s = live_->draw(panel_.state(), panel_.applied(), &face_); s) {
        have_face_ = true;
      } else {
        note(s.message, true);
      }
      need_draw = false;
    }
    compose(face_);
    // let Qt paint the frame now: the latency of a change ends when its frame is on screen
    const std::uint64_t view_before = panel_.view_version();
    const int first_key = cv::pollKey();
    draw_ms += ms_since(td);
    ++total_frames;
    ++window_frames_;
    // the longest time between two frames on screen (a stall of the window, whatever its cause)
    if (shown_first_frame_) longest_gap_ms = std::max(longest_gap_ms, ms_since(last_shown));
    last_shown = Clock::now();
    shown_first_frame_ = true;
    if (frame_carries_change_) {
      const auto shown = Clock::now();
      latencies_ms_.push_back(std::chrono::duration<double, std::milli>(shown - carried_time_).count());
      frame_carries_change_ = false;
      if (latency_log_)
        std::fprintf(latency_log_, "change %.6f shown %.6f\n",
                     std::chrono::duration<double>(carried_time_.time_since_epoch()).count(),
                     std::chrono::duration<double>(shown.time_since_epoch()).count());
    }
    if (panel_.pending_frames() > 0) --panel_.pending_frames();
    handle_key(first_key);
    // events: keys, sliders, buttons; wait out the rest of the frame period
    const double spent = ms_since(tick);
    const int wait = std::max(1, static_cast<int>(period_ms - spent));
    handle_key(cv::waitKeyEx(wait));
    for (int arrow : take_qt_arrows()) handle_key(arrow);
    if (panel_.view_version() != view_before) need_draw = true;
    if (cv::getWindowProperty(kFaceWindow, cv::WND_PROP_VISIBLE) < 1) {
      if (!quitting_) note("window closed", false);
      quitting_ = window_closed_ = true;
    }
    const double window_ms = ms_since(window_start_);
    if (window_ms >= 1000) {
      fps_ = window_frames_ * 1000.0 / window_ms;
      steps_per_s_ = window_steps_ * 1000.0 / window_ms;
      window_frames_ = 0;
      window_steps_ = 0;
      window_start_ = Clock::now();
    }
  }
  worker_.stop();
  for (const PanelReply& r : worker_.take_results()) {
    if (!r.ok) ++failures_;
    note(r.text, !r.ok);
  }
  cv::destroyAllWindows();
  const double secs = ms_since(t_start) / 1000.0;
  std::ostringstream s;
  s << "panel: " << total_frames << " frames in " << fixed(secs, 1) << " s: " << fixed(total_frames / secs, 1)
    << " frames/s displayed, " << fixed(total_steps / secs, 0) << (panel_.quasi_static() ? " solver iterations/s" : " steps/s")
    << "; per frame: " << (panel_.quasi_static() ? "solve " : "simulate ")
    << fixed(total_frames ? sim_ms / total_frames : 0, 1) << " ms, draw and show "
    << fixed(total_frames ? draw_ms / total_frames : 0, 1) << " ms, longest gap between frames "
    << fixed(longest_gap_ms, 1) << " ms";
  if (!latencies_ms_.empty()) {
    std::vector<double> l = latencies_ms_;
    std::sort(l.begin(), l.end());
    const double mean = std::accumulate(l.begin(), l.end(), 0.0) / l.size();
    s << "; control change to frame: median " << fixed(l[l.size() / 2], 1) << " ms, mean " << fixed(mean, 1)
      << " ms, max " << fixed(l.back(), 1) << " ms over " << l.size() << " changes";
  }
  const std::string controls = panel_.request_options();
  s << "; at the end: view " << panel_.view() << ", controls " << (controls.empty() ? "neutral" : controls);
  std::cout << s.str() << "\n" << std::flush;
  return opt_.strict && failures_ > 0 ? 1 : 0;
}

}  // namespace

int run_panel_gui(const World& world, ControlPanel& panel, const GuiOptions& options) {
  PanelWindow window(world, panel, options);
  return window.run();
}

}  // namespace physface
