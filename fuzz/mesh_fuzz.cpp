// libFuzzer target for mesh import: any bytes through the PLY and OBJ readers and the checks that
// follow them (finish_raw_mesh, check_mesh). Built with ASan and UBSan by scripts/fuzz; a crash, a
// sanitizer report, a hang or a broken invariant of an accepted mesh is a find.
#include <cmath>
#include <cstdint>
#include <string_view>

#include "physface/io/mesh_readers.h"

namespace {

// what every accepted mesh must satisfy; a violation is reported as a crash
void check_invariants(const physface::TriMesh& mesh) {
  if (mesh.n_vertices() <= 0 || mesh.n_triangles() <= 0) __builtin_trap();
  if (!mesh.vertices.allFinite() || mesh.vertices.cwiseAbs().maxCoeff() > physface::kMaxMeshCoordinate) __builtin_trap();
  for (physface::Index t = 0; t < mesh.n_triangles(); ++t)
    for (int k = 0; k < 3; ++k)
      if (mesh.triangles(k, t) < 0 || mesh.triangles(k, t) >= mesh.n_vertices()) __builtin_trap();
}

void import(std::string_view bytes, bool ply) {
  physface::RawMesh raw;
  const physface::Status s = ply ? physface::parse_ply(bytes, "fuzz.ply", &raw) : physface::parse_obj(bytes, "fuzz.obj", &raw);
  if (!s) {
    if (s.message.find('\n') != std::string::npos) __builtin_trap();  // one line, always
    return;
  }
  physface::TriMesh mesh;
  std::vector<std::string> warnings;
  if (physface::finish_raw_mesh("fuzz", raw, &mesh, warnings)) check_invariants(mesh);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  import(bytes, true);
  import(bytes, false);
  return 0;
}
