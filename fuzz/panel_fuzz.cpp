// libFuzzer target for the panel's command language (what --script files, the terminal menu and
// the window's keys all go through): each input line is one command to a fresh ControlPanel on the
// default face, with a frame of the live simulation at the first `frames` and at the end. Checked
// after every command:
// a rejected command says why; queued saves stay in the panel's folder and resolve; the applied
// controls stay valid; the live state stays finite with no watchdog stop (the panel only accepts
// valid settings). A take written by `take` must load back as an animation script.
// Lines with a '/' and `folder` commands are skipped: saves must stay in the scratch folder.
// Save jobs are checked, not run (each would settle from rest, 0.3 s, and write a PNG).
#include <filesystem>
#include <sstream>

#include "app/panel.h"
#include "fuzz_support.h"
#include "physface/io/timeline_io.h"

namespace {

constexpr int kMaxLines = 64;

const std::string& scratch_folder() {
  static const std::string dir = [] {
    const std::string d = fuzz::scratch_path("panel");
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

bool skipped(const std::string& line) {
  if (line.find('/') != std::string::npos) return true;
  const std::vector<std::string> words = physface::split_words(line);
  return !words.empty() && (words[0] == "folder" || words[0] == "Folder" || words[0] == "FOLDER");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const physface::World& w = fuzz::default_world();
  const std::string& folder = scratch_folder();
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(folder, ec)) std::filesystem::remove_all(entry.path(), ec);
  physface::PanelOptions options;
  options.folder = folder;
  options.defer_frames = true;  // `frames N` is counted here, one frame at most
  options.steps_per_frame = 1;
  physface::ControlPanel panel(w, options);
  std::istringstream in{std::string(reinterpret_cast<const char*>(data), size)};
  int lines = 0;
  bool stepped = false;
  for (std::string line; std::getline(in, line) && lines < kMaxLines; ++lines) {
    if (skipped(line)) continue;
    const physface::PanelReply r = panel.execute(line);
    if (!r.ok && r.text.empty()) fuzz::fail("a rejected command that does not say why");
    for (const physface::SaveJob& job : panel.take_jobs()) {
      if (job.path.rfind(folder + "/", 0) != 0) fuzz::fail("a save outside the panel's folder");
      if (job.kind != physface::SaveJob::Kind::snapshot) fuzz::check_request(w, w.facs, job.request);
    }
    // the first `frames N` gets one frame, and the input's end another: the live simulation under
    // the new controls, with its watchdog (a step costs about 25 ms under the sanitizers)
    int& frames = panel.pending_frames();
    if (frames > 0 && !stepped) {
      panel.advance();
      stepped = true;
    }
    frames = 0;
    fuzz::check_controls(w, panel.applied());
    fuzz::check_controls(w, panel.target());
    if (panel.diverged()) fuzz::fail("a watchdog stop at settings the panel accepted");
    if (!panel.state().x.allFinite()) fuzz::fail("a non-finite live state");
  }
  panel.advance();
  if (panel.diverged()) fuzz::fail("a watchdog stop at settings the panel accepted");
  if (!panel.keys().empty()) {
    const std::string script = folder + "/take-check.toml";
    fuzz::write_input(script, panel.take_script());
    physface::Timeline tl;
    if (physface::Status s = physface::load_timeline(script, &tl); !s) {
      std::fprintf(stderr, "%s\n", s.message.c_str());
      fuzz::fail("a take that does not load back as a script");
    }
  }
  return 0;
}
