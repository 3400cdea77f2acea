// Every writer of a finished output goes through write_file_atomically: a write that fails on its
// last block (here: a file size limit, as a full disk would) leaves the old file whole and no
// temporary behind. Run in a child process, whose RLIMIT_FSIZE does not touch the test runner.
#include <gtest/gtest.h>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "physface/io/gltf_io.h"
#include "physface/io/image_io.h"
#include "physface/io/mesh_io.h"
#include "physface/io/temporary_file.h"
#include "support/files.h"

namespace physface {
namespace {

namespace fs = std::filesystem;

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// runs `write` in a child limited to `limit` bytes per file; the child's exit code says whether the
// write failed (1), left the old target as it was (2) and left no temporary (4): 7 is all three
int failing_write(const std::string& dir, const std::string& target, rlim_t limit, const std::function<Status()>& write) {
  std::ofstream(target, std::ios::binary) << "the old file";
  const pid_t pid = fork();
  if (pid == 0) {
    std::signal(SIGXFSZ, SIG_IGN);  // a write past the limit fails with EFBIG instead of killing
    rlimit r{limit, limit};
    setrlimit(RLIMIT_FSIZE, &r);
    const Status s = write();
    int code = s.ok ? 0 : 1;
    if (read_all(target) == "the old file") code |= 2;
    bool temporary = false;
    for (const auto& e : fs::directory_iterator(dir)) temporary |= e.path().filename().string().find(".tmp-") != std::string::npos;
    if (!temporary) code |= 4;
    _exit(code);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(AtomicWrite, AFailingLastBlockLeavesTheOldFileAndNoTemporary) {
  const std::string dir = test::fresh_dir("physface_atomic", "limit");
  const std::string big(1 << 20, 'x');
  EXPECT_EQ(failing_write(dir, dir + "/raw.bin", 65536, [&] { return write_file_atomically(dir + "/raw.bin", big); }), 7);
  // 1000 bytes stay in the stream's buffer until close() writes them (libstdc++ writes pieces of
  // 1 kB and more at once): only the final flush fails, and a writer that checked the stream
  // before closing it renamed the truncated file into place
  const std::string buffered(1000, 'y');
  EXPECT_EQ(failing_write(dir, dir + "/last.bin", 512, [&] { return write_file_atomically(dir + "/last.bin", buffered); }), 7);
  // below the limit the same call writes the file
  EXPECT_EQ(failing_write(dir, dir + "/small.bin", 65536, [&] { return write_file_atomically(dir + "/small.bin", "new"); }), 4);
  EXPECT_EQ(read_all(dir + "/small.bin"), "new");
}

TEST(AtomicWrite, EveryWriterOfAFinishedFileUsesIt) {
  const std::string dir = test::fresh_dir("physface_atomic", "writers");
  // a mesh (OBJ, written by physface itself), a glTF rig and a PNG, each larger than the limit
  Matrix3X v = Matrix3X::Random(3, 20000);
  Matrix3Xi t(3, 1);
  t << 0, 1, 2;
  EXPECT_EQ(failing_write(dir, dir + "/m.obj", 65536, [&] { return write_mesh(dir + "/m.obj", v, t); }), 7);
  GltfDocument d;
  GltfMesh m;
  m.name = "big";
  m.positions = v;
  m.normals = Matrix3X::Zero(3, v.cols());
  m.normals.row(2).setOnes();
  m.triangles = t;
  d.meshes.push_back(m);
  d.nodes.push_back({"n", 0, Vec3::Zero(), {}, ""});
  d.roots = {0};
  EXPECT_EQ(failing_write(dir, dir + "/r.glb", 65536, [&] { return write_glb(dir + "/r.glb", d); }), 7);
  Image image;
  image.width = image.height = 512;
  image.rgb.resize(512 * 512 * 3);
  for (std::size_t k = 0; k < image.rgb.size(); ++k) image.rgb[k] = static_cast<std::uint8_t>((k * 2654435761u) >> 24);
  EXPECT_EQ(failing_write(dir, dir + "/i.png", 65536, [&] { return write_png(dir + "/i.png", image); }), 7);
}

}  // namespace
}  // namespace physface
