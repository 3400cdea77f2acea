// libFuzzer target for batch files: any bytes as a list of stills (TOML); each still of an
// accepted file is resolved against the default face as `physface batch` does before rendering.
// Accepted names must be safe file names, distinct; an error must be one line naming the file.
#include <set>

#include "fuzz_support.h"
#include "physface/io/batch_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = fuzz::scratch_path("batch.toml");
  fuzz::write_input(path, std::string_view(reinterpret_cast<const char*>(data), size));
  const physface::World& w = fuzz::default_world();
  std::vector<physface::BatchStill> stills;
  const physface::Status s = physface::load_batch(path, "frontal", &stills);
  fuzz::check_error(s, path);
  if (!s) return 0;
  if (stills.empty()) fuzz::fail("an accepted batch without stills");
  std::set<std::string> names;
  for (const auto& still : stills) {
    if (still.name.empty() || still.name.size() > 200 || still.name == "." || still.name == "..") fuzz::fail("an unsafe still name");
    for (unsigned char c : still.name)
      if (c < 0x20 || c == 0x7f || c == '/') fuzz::fail("a still name with a control character or a slash");
    if (!names.insert(still.name).second) fuzz::fail("two stills of one name");
    fuzz::check_request(w, w.facs, still.request);
  }
  return 0;
}
