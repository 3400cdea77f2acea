// libFuzzer target for animation scripts: any bytes as a script (TOML); an accepted script is
// sampled over its whole duration and every blended request resolved against the default face.
// An error must be one line naming the file.
#include <cmath>

#include "fuzz_support.h"
#include "physface/io/timeline_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = fuzz::scratch_path("script.toml");
  fuzz::write_input(path, std::string_view(reinterpret_cast<const char*>(data), size));
  const physface::World& w = fuzz::default_world();
  physface::Timeline tl;
  const physface::Status s = physface::load_timeline(path, &tl);
  fuzz::check_error(s, path);
  if (!s) return 0;
  if (!(std::isfinite(tl.duration) && tl.duration > 0) || tl.frame_every < 1) fuzz::fail("an accepted script without a duration");
  for (const auto& e : tl.events)
    for (int k = 0; k <= 16; ++k) {
      const double wgt = e.weight(tl.duration * k / 16.0);
      if (!(wgt >= 0 && wgt <= 1)) fuzz::fail("an event weight outside 0..1");
    }
  for (int k = 0; k <= 8; ++k) fuzz::check_request(w, w.facs, tl.at(tl.duration * k / 8.0));
  return 0;
}
