// libFuzzer target for FACS tables: any bytes as action units and expressions (TOML) over the
// default face's muscle rig; every AU and expression of an accepted table is then resolved at
// intensity 1 and at the extreme 2. An error must be one line naming the file.
#include "fuzz_support.h"
#include "physface/io/muscle_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = fuzz::scratch_path("facs.toml");
  fuzz::write_input(path, std::string_view(reinterpret_cast<const char*>(data), size));
  const physface::World& w = fuzz::default_world();
  physface::FacsTable table;
  const physface::Status s = physface::load_facs_table(path, w.rig, &table);
  fuzz::check_error(s, path);
  if (!s) return 0;
  for (const auto& au : table.aus) {
    for (const auto& m : au.muscles)
      if (m.muscle < 0 || m.muscle >= w.rig.n_muscles()) fuzz::fail("an AU names a muscle outside the rig");
    for (double intensity : {1.0, 2.0}) {
      physface::ControlRequest r;
      r.aus.push_back({au.id, intensity});
      fuzz::check_request(w, table, r);
    }
  }
  for (const auto& e : table.expressions)
    for (double emphasis : {1.0, 2.0}) {
      physface::ControlRequest r;
      r.expressions.push_back({e.name, emphasis});
      fuzz::check_request(w, table, r);
    }
  return 0;
}
