#pragma once
// The interactive control panel (T&W90 §5.2: "a menu driven interface which allows the
// specification of jaw rotation and individual muscle contractions. The simulation runs
// continuously and rendering occurs every 5 time steps").
//
// ControlPanel is a pure state machine over one World: text commands in, replies out, a live
// simulation advanced in bounded batches by whoever drives it. It opens no window and no GL
// context, so the tests drive it directly. The desktop window (panel_gui.cpp) and the terminal
// menu (TerminalMenu below) are front ends that turn clicks, keys and typed lines into the same
// commands. Saving a still or a mesh does not use the live state: it settles from rest with
// session.h's settle(), exactly as `physface render` / `physface equilibrium` do (Saver).
#include <cstdint>
#include <functional>
#include <istream>
#include <string>
#include <vector>

#include "physface/app/session.h"
#include "physface/render/image.h"

namespace physface {

struct PanelOptions {
  // quasi-static: every frame continues a static solve (L-BFGS, warm from the pose on screen) under
  // the dialed controls, so the face is at the pose the sliders say, not on its way there;
  // dynamic: the paper's RK2 relaxation, steps_per_frame steps a frame, the controls ramped in
  bool quasi_static = false;
  int static_iterations_per_frame = 40;  // quasi-static: L-BFGS iterations a frame (1..100000)
  int steps_per_frame = 5;       // dynamic: simulation steps between displayed frames (the paper: 5)
  std::string folder = ".";      // where saves go unless a path is absolute
  std::string view = "frontal";  // initial camera: frontal | oblique | AZ,EL
  bool defer_frames = false;     // `frames N` is left to the front end (the window shows N frames)
  std::string render_args;       // scene/view arguments echoed in the equivalent render command
};

/// What one command did.
struct PanelReply {
  bool ok = true;     // false: the input was rejected or the action failed (text says why)
  bool quit = false;  // the command asked to end the session
  std::string text;   // for the terminal or the status line; may hold several lines
};

/// A file to write. Stills and meshes settle from rest under `request` (one code path with
/// render / equilibrium); a snapshot draws the live state as it is.
struct SaveJob {
  enum class Kind { still, mesh, snapshot };
  Kind kind = Kind::still;
  std::string path;
  ControlRequest request;      // still, mesh
  std::string view;            // still, snapshot
  SimState state;              // snapshot
  std::string state_note;      // snapshot: what the live state was ("the live state at t = 2.50, not settled")
  Controls controls;           // snapshot
  std::string equivalent;      // the physface command line that writes the same file
};

/// Draws a state from a camera view ("frontal", "oblique", "AZ,EL") into an image.
using DrawFn = std::function<Status(const SimState&, const Controls&, const std::string& view, Image*)>;

/// Runs save jobs. Keeps the last settled state, so a still and a mesh at the same controls
/// settle once (settle() is deterministic, so reuse changes nothing).
class Saver {
 public:
  Saver(const World& world, DrawFn draw);
  PanelReply run(const SaveJob& job);

 private:
  const World& world_;
  DrawFn draw_;
  bool have_cache_ = false;
  SettleResult cache_;
};

class ControlPanel {
 public:
  explicit ControlPanel(const World& world, PanelOptions options = {});

  /// Executes one command line (see help_text()). Never throws on bad input.
  PanelReply execute(const std::string& line);
  std::string help_text() const;

  /// Advances the live simulation by `steps` (steps_per_frame when negative) unless paused or
  /// diverged, ramping the applied controls toward the targets at the scene's ramp rate, then
  /// runs the watchdog. Returns the steps taken.
  int advance(int steps = -1);

  // the live simulation
  const SimState& state() const { return state_; }
  const Controls& target() const { return target_; }    // what the sliders say
  const Controls& applied() const { return applied_; }  // what the tissue feels now (ramped)
  bool paused() const { return paused_; }
  bool diverged() const { return diverged_; }
  const std::string& divergence() const { return divergence_; }
  /// Largest node speed and residual force of the live state (one force evaluation).
  Residual live_residual();
  /// True when the live state meets the scene's equilibrium tolerances.
  bool live_settled();

  // settings
  const std::string& view() const { return view_; }
  int steps_per_frame() const { return options_.steps_per_frame; }
  bool quasi_static() const { return options_.quasi_static; }
  Real emphasis() const { return emphasis_; }
  const std::string& active_expression() const { return expression_; }
  const std::string& folder() const { return options_.folder; }
  bool symmetric() const { return symmetric_; }
  const World& world() const { return world_; }
  /// A muscle name or its 1-based number from `list`.
  bool knows_muscle(const std::string& token) const { return find_muscle(token) >= 0; }

  /// Incremented by every change of the targets, the view or the simulation (for front ends
  /// that mirror the panel: sliders, latency measurement).
  std::uint64_t control_version() const { return control_version_; }
  std::uint64_t view_version() const { return view_version_; }

  /// The targets as a request (every non-zero muscle by name, and the jaw), and as the
  /// equivalent command-line options ("--muscle a=0.3 --jaw 5").
  ControlRequest request() const;
  std::string request_options() const;

  /// Save jobs queued by still / mesh / snapshot since the last call.
  std::vector<SaveJob> take_jobs();
  /// Frames requested by `frames N` when defer_frames is set (the front end counts them down).
  int& pending_frames() { return pending_frames_; }

  /// A take: the controls keyed at times (`key [SECONDS]`), in time order. `take FILE.toml`
  /// writes it as an animation script whose controls at each key time are exactly the key's and
  /// run linearly between keys (take_script()), so `animate` plays back what was dialed.
  struct Key {
    Real time = 0;
    Controls controls;
  };
  const std::vector<Key>& keys() const { return keys_; }
  std::string take_script() const;

 private:
  PanelReply cmd_muscle(const std::vector<std::string>& args);
  PanelReply cmd_jaw(const std::vector<std::string>& args);
  PanelReply cmd_expression(const std::vector<std::string>& args);
  PanelReply cmd_emphasis(const std::vector<std::string>& args);
  PanelReply cmd_au(const std::vector<std::string>& args);
  PanelReply cmd_view(const std::vector<std::string>& args);
  PanelReply cmd_orbit(const std::vector<std::string>& args);
  PanelReply cmd_frames(const std::vector<std::string>& args);
  PanelReply cmd_folder(const std::vector<std::string>& args);
  PanelReply cmd_save(SaveJob::Kind kind, const std::vector<std::string>& args);
  PanelReply cmd_symmetric(const std::vector<std::string>& args);
  PanelReply cmd_key(const std::vector<std::string>& args);
  PanelReply cmd_unkey(const std::vector<std::string>& args);
  PanelReply cmd_take(const std::vector<std::string>& args);
  PanelReply list_keys() const;
  PanelReply list() const;
  PanelReply status();
  void reset();
  void changed() { ++control_version_; }
  Index find_muscle(const std::string& token) const;
  std::string muscle_choices() const;
  std::string next_free_name(const std::string& stem, const std::string& ext) const;  // stem_001.ext, ...
  Status resolve_path(const std::string& name, const std::string& ext_default,
                      const std::vector<std::string>& allowed_ext, std::string* path) const;

  const World& world_;
  PanelOptions options_;
  SimState state_;
  SimScratch scratch_;
  Controls target_, applied_, neutral_;
  bool paused_ = false, diverged_ = false, symmetric_ = false;
  bool pose_solved_ = false;  // quasi-static: the state is the equilibrium under applied_
  std::string divergence_;
  std::string view_ = "frontal";
  Real emphasis_ = 1.0;
  std::string expression_;  // the expression the targets follow ("" after a manual change)
  std::uint64_t control_version_ = 0, view_version_ = 0;
  std::vector<SaveJob> jobs_;
  int pending_frames_ = 0;
  mutable std::vector<std::string> names_given_;  // automatic names handed out (files may not exist yet)
  std::vector<Key> keys_;
};

/// The numbered terminal menu in the spirit of the original: choices 1..9 and 0 lead through
/// prompts to panel commands; any panel command may also be typed directly. Saves run at once
/// through the Saver. Output goes to the returned text; nothing here touches a terminal.
/// Interactive, the simulation catches up with every command before the next prompt (to the pose,
/// within a budget of kCatchUpSteps steps or solver iterations), so what `snapshot` saves and the
/// status line show is the pose the controls say, and each reply ends with that status line.
class TerminalMenu {
 public:
  static constexpr int kCatchUpSteps = 20000;
  /// `interactive`: show the menu and the prompts (--tui); off for --script (echo commands, and the
  /// simulation advances only on `frames`, as a script says).
  TerminalMenu(ControlPanel& panel, Saver& saver, bool interactive);
  /// "t = 40.20 s, at the pose (residual 3e-07); 4 muscles contracted, jaw 4.0 deg, happiness x1"
  std::string status_line();
  /// The contracted muscles as bars: "  zygomatic_major_left   ##########.......... 0.50".
  std::string overview() const;
  /// The greeting and the menu.
  std::string banner() const;
  std::string menu() const;
  /// The prompt for the next line.
  std::string prompt() const;
  /// Feeds one line (without the newline). Text to print in reply.text.
  PanelReply feed(const std::string& line);
  /// Number of rejected commands so far.
  int failures() const { return failures_; }

 private:
  PanelReply run(const std::string& command);
  PanelReply back_to_menu(PanelReply r);
  void catch_up();
  ControlPanel& panel_;
  Saver& saver_;
  bool interactive_;
  // a numbered choice in progress: which one and the answers given so far
  int choice_ = 0;
  std::vector<std::string> answers_;
  int failures_ = 0;
};

/// What a key pressed in the panel's window asks for. OpenCV's waitKeyEx reports the backend's own
/// codes: GTK keysyms for the arrows (0xFF51..0xFF54), Qt key codes with the HighGUI Qt backend
/// that Debian's OpenCV uses (Qt::Key_Left..Key_Down, 0x01000012..0x01000015), Windows virtual keys
/// shifted by 16 bits. Letters and digits come as their characters.
enum class PanelKey {
  none, quit, toggle, reset, neutral, still, mesh, snapshot, frontal, oblique, help, symmetric,
  emphasis_up, emphasis_down, orbit_left, orbit_right, orbit_up, orbit_down, key, take,
  expression_1, expression_2, expression_3, expression_4, expression_5, expression_6
};
PanelKey panel_key(int code);

/// The panel command a key sends ("" for none, and for help, which the window shows itself).
/// Emphasis keys step by 10 percentage points from the panel's emphasis.
std::string key_command(PanelKey key, const ControlPanel& panel);

/// Reads one line of at most max_len characters (the rest of a longer line is discarded and
/// *too_long set). Strips "\r\n". False at end of input with nothing read.
bool read_bounded_line(std::istream& in, std::string* line, std::size_t max_len, bool* too_long);

/// A line shown back to the user: non-printable bytes as '?', at most `max` characters.
std::string printable(const std::string& text, std::size_t max = 60);

/// Splits a command line on blanks.
std::vector<std::string> split_words(const std::string& line);

}  // namespace physface
