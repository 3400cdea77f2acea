#include "physface/io/timeline_io.h"

#include "io/toml_reader_internal.h"

namespace physface {

namespace {
constexpr Real kMaxScriptSeconds = 3600.0;  // the longest script, and the latest time an event may name
// AU 45 (blink) given only its start: a spontaneous blink's time course (closing 0.1 s, closed
// 0.05 s, opening 0.15 s, as the eyelid literature has it: opening is the slower phase)
constexpr int kBlinkAu = 45;
constexpr Real kBlinkClosing = 0.10, kBlinkClosed = 0.05, kBlinkOpening = 0.15;
}  // namespace

Status load_timeline(const std::string& path, Timeline* out) {
  toml::table root;
  if (Status s = parse_toml_file(path, &root); !s) return s;
  Timeline tl;
  tl.source = path;
  try {
    TomlTable top(path, root, "");
    {
      TomlTable t = top.sub("script");
      tl.duration = t.real("duration", tl.duration, 0.0, kMaxScriptSeconds, true);
      tl.frame_every = t.integer("frame_every", tl.frame_every, 1, 100000);
      t.done();
    }
    if (const toml::node* en = top.node("event")) {
      const toml::array* arr = en->as_array();
      if (!arr) top.fail(*en, "event", "expected [[event]] tables");
      for (std::size_t k = 0; k < arr->size(); ++k) {
        const toml::table* tt = arr->get(k)->as_table();
        if (!tt) top.fail(*en, "event", "expected [[event]] tables");
        TomlTable t(path, *tt, "event[" + std::to_string(k) + "]");
        TimelineEvent e;
        e.source = toml_where(path, tt->source());
        int kinds = 0;
        if (t.has("expression")) {
          ++kinds;
          ControlRequest::Expr x;
          x.name = t.string("expression", "");
          x.emphasis = t.real("emphasis", 1.0, 0.0, kMaxEmphasis);
          e.request.expressions.push_back(x);
        }
        if (t.has("au")) {
          ++kinds;
          ControlRequest::Au a;
          a.id = t.integer("au", 0, 1, 100);
          a.intensity = t.real("intensity", 1.0, 0.0, kMaxIntensity);
          e.request.aus.push_back(a);
        }
        if (t.has("muscle")) {
          ++kinds;
          ControlRequest::Muscle m;
          m.name = t.string("muscle", "");
          m.value = t.real("value", 1.0, 0.0, 1.0);
          e.request.muscles.push_back(m);
        }
        if (t.has("jaw")) {
          ++kinds;
          e.request.jaw_deg = t.real("jaw", 0.0, -45.0, 60.0);
        }
        if (kinds != 1) t.fail_table("each event sets exactly one of expression, au, muscle or jaw");
        // times within the longest script (release and end are absent to hold to the end)
        e.start = t.real("start", 0.0, 0.0, kMaxScriptSeconds);
        const bool blink = !e.request.aus.empty() && e.request.aus[0].id == kBlinkAu && !t.has("apex") &&
                           !t.has("release") && !t.has("end");
        if (blink) {
          // a blink given only its start: the lids close in 0.1 s, stay 0.05 s and open in 0.15 s
          e.apex = e.start + kBlinkClosing;
          e.release = e.apex + kBlinkClosed;
          e.end = e.release + kBlinkOpening;
        } else {
          e.apex = t.real("apex", e.start, 0.0, kMaxScriptSeconds);
          e.release = t.has("release") ? t.real("release", 0.0, 0.0, kMaxScriptSeconds) : -1.0;
          if (t.has("end") && !t.has("release")) t.fail_table("end needs a release (omit both to hold to the end)");
          e.end = t.has("end") ? t.real("end", 0.0, 0.0, kMaxScriptSeconds) : e.release;
        }
        const std::string interp = t.string("interpolation", "smooth", {"smooth", "linear"});
        e.interpolation = interp == "linear" ? Interpolation::linear : Interpolation::smooth;
        if (e.apex < e.start) t.fail_table("apex must not come before start");
        if (e.release >= 0 && e.release < e.apex) t.fail_table("release must not come before apex");
        if (e.release >= 0 && e.end < e.release) t.fail_table("end must not come before release");
        t.done();
        tl.events.push_back(e);
      }
    }
    top.done();
  } catch (const TomlError& e) {
    return Status::error(e.message);
  }
  *out = std::move(tl);
  return Status::success();
}

}  // namespace physface
