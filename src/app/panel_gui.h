#pragma once
// The desktop front end of the control panel: an OpenCV HighGUI window (Qt on Debian) with the
// face, a status line and a help overlay, and a controls window with clickable buttons and a
// trackbar per muscle, the jaw and the emphasis.
#include <string>
#include <vector>

#include "app/face_view.h"
#include "app/panel.h"

namespace physface {

struct GuiOptions {
  ViewArgs stills;                   // view, size, supersampling and debug view of saved stills
  int live_supersample = 1;          // supersampling of the live view (1 keeps it fast)
  double max_fps = 60;               // cap on displayed frames per second; 0 = as fast as possible
  std::vector<std::string> script;   // commands to run first (--script FILE)
  bool script_from_stdin = false;    // --script -: read commands from standard input as they come
  double quit_after = 0;             // wall seconds after which the panel quits by itself; 0 = never
  bool strict = false;               // exit 1 when a scripted command failed
  std::string latency_log;           // write "change <t> shown <t>" lines (steady clock, seconds) here
};

/// Runs the window until `quit` (typed in the script, a key, a button, or closing the window)
/// and returns the exit code. Needs $DISPLAY. Prints replies and a frames/s and latency summary
/// to standard output.
int run_panel_gui(const World& world, ControlPanel& panel, const GuiOptions& options);

}  // namespace physface
