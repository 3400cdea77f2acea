// assimp for the formats physface does not read itself (STL, glTF, FBX, ...), run in a child process
// with a time limit: assimp's readers are known to abort, crash and loop on malformed files, and a
// crash or hang in the child becomes one clear error in the parent, never the parent's own.
#include "assimp_import.h"

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <string>

#include "checked_size.h"

namespace physface {
namespace {

constexpr std::uint32_t kMagic = 0x70664d31;  // "pfM1"

void append(std::string& out, const void* p, std::size_t n) { out.append(static_cast<const char*>(p), n); }

// what the child sends: a message, or the meshes' triangles over their concatenated vertices
std::string import_in_child(const std::string& path) {
  std::string out;
  append(out, &kMagic, 4);
  auto failure = [&](const std::string& why) {
    const std::uint8_t ok = 0;
    const auto n = static_cast<std::uint32_t>(why.size());
    append(out, &ok, 1);
    append(out, &n, 4);
    out += why;
    return out;
  };
  Assimp::Importer importer;
  const aiScene* scene =
      importer.ReadFile(path, aiProcess_Triangulate | aiProcess_SortByPType | aiProcess_ValidateDataStructure);
  if (!scene || !scene->mRootNode) return failure("not a mesh assimp can read (" + std::string(importer.GetErrorString()) + ")");
  std::string positions, triangles;
  std::uint64_t n_vertices = 0, n_triangles = 0;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* am = scene->mMeshes[m];
    if (!am || !(am->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    if (am->mNumVertices > 0 && !am->mVertices) return failure("mesh " + std::to_string(m) + " has no vertex array");
    if (am->mNumFaces > 0 && !am->mFaces) return failure("mesh " + std::to_string(m) + " has no face array");
    for (unsigned v = 0; v < am->mNumVertices; ++v) {
      const float xyz[3] = {am->mVertices[v].x, am->mVertices[v].y, am->mVertices[v].z};
      append(positions, xyz, sizeof xyz);
    }
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& face = am->mFaces[f];
      if (face.mNumIndices != 3) continue;
      if (!face.mIndices) return failure("face " + std::to_string(f) + " of mesh " + std::to_string(m) + " has no indices");
      std::uint64_t corner[3];
      for (int k = 0; k < 3; ++k) {
        if (face.mIndices[k] >= am->mNumVertices)
          return failure("face " + std::to_string(f) + " of mesh " + std::to_string(m) + " refers to vertex " +
                         std::to_string(face.mIndices[k]) + " of " + std::to_string(am->mNumVertices));
        corner[k] = n_vertices + face.mIndices[k];
      }
      append(triangles, corner, sizeof corner);
      ++n_triangles;
    }
    n_vertices += am->mNumVertices;
  }
  const std::uint8_t ok = 1;
  append(out, &ok, 1);
  append(out, &n_vertices, 8);
  append(out, &n_triangles, 8);
  out += positions;
  out += triangles;
  return out;
}

bool write_all(int fd, const std::string& bytes) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<std::size_t>(n);
  }
  return true;
}

Status decode(const std::string& path, const std::string& reply, RawMesh* mesh) {
  const auto broken = Status::error(path + ": the importer's reply is malformed (" + std::to_string(reply.size()) + " bytes)");
  std::size_t at = 0;
  auto take = [&](void* p, std::size_t n) {
    if (reply.size() - at < n) return false;
    std::memcpy(p, reply.data() + at, n);
    at += n;
    return true;
  };
  std::uint32_t magic = 0;
  std::uint8_t ok = 0;
  if (!take(&magic, 4) || magic != kMagic || !take(&ok, 1)) return broken;
  if (!ok) {
    std::uint32_t n = 0;
    if (!take(&n, 4) || reply.size() - at < n) return broken;
    return Status::error(path + ": " + reply.substr(at, n));
  }
  std::uint64_t nv = 0, nt = 0;
  if (!take(&nv, 8) || !take(&nt, 8)) return broken;
  std::size_t pos_bytes = 0, tri_bytes = 0, total = 0;
  if (!checked_mul(nv, 12, &pos_bytes) || !checked_mul(nt, 24, &tri_bytes) || !checked_add(pos_bytes, tri_bytes, &total) ||
      total != reply.size() - at)
    return broken;
  RawMesh out;
  out.weld_by_position = true;  // assimp splits vertices per face corner in most formats
  out.positions.resize(nv);
  for (auto& p : out.positions) {
    float xyz[3] = {0, 0, 0};
    take(xyz, sizeof xyz);
    p = {xyz[0], xyz[1], xyz[2]};
  }
  out.triangles.resize(nt);
  for (auto& t : out.triangles) {
    std::uint64_t c[3] = {0, 0, 0};
    take(c, sizeof c);
    for (int k = 0; k < 3; ++k) {
      if (c[k] >= nv) return broken;
      t[static_cast<std::size_t>(k)] = static_cast<std::int64_t>(c[k]);
    }
  }
  *mesh = std::move(out);
  return Status::success();
}

}  // namespace

Status import_with_assimp(const std::string& path, double time_limit_s, RawMesh* mesh) {
  int fds[2];
  if (::pipe(fds) != 0) return Status::error(path + ": cannot start the importer (pipe: " + std::strerror(errno) + ")");
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    return Status::error(path + ": cannot start the importer (fork: " + std::strerror(errno) + ")");
  }
  if (pid == 0) {
    ::close(fds[0]);
    const rlimit no_core{0, 0};  // a crash in the child is expected on hostile files; leave no core file
    ::setrlimit(RLIMIT_CORE, &no_core);
    // assimp prints its assertion failures; the parent gives the user one line of its own instead
    if (const int null = ::open("/dev/null", O_WRONLY); null >= 0) ::dup2(null, STDERR_FILENO);
    int code = 0;
    try {
      code = write_all(fds[1], import_in_child(path)) ? 0 : 1;
    } catch (...) {
      code = 4;  // std::bad_alloc or an assimp exception: the parent reports the missing reply
    }
    ::_exit(code);  // no atexit handlers or destructors of the parent's objects in the child
  }
  ::close(fds[1]);
  std::string reply;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(time_limit_s);
  bool timed_out = false;
  char buffer[1 << 16];
  while (true) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0) { timed_out = true; break; }
    pollfd p{fds[0], POLLIN, 0};
    const int r = ::poll(&p, 1, static_cast<int>(std::min<long long>(left, 1000)));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) continue;
    const ssize_t n = ::read(fds[0], buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // end of the reply
    reply.append(buffer, static_cast<std::size_t>(n));
  }
  ::close(fds[0]);
  if (timed_out) ::kill(pid, SIGKILL);
  int wstatus = 0;
  while (::waitpid(pid, &wstatus, 0) < 0 && errno == EINTR) {
  }
  if (timed_out)
    return Status::error(path + ": the importer did not finish within " + std::to_string(static_cast<int>(time_limit_s)) +
                         " s (a malformed file can make assimp loop); stopped");
  if (WIFSIGNALED(wstatus))
    return Status::error(path + ": the importer crashed on this file (" + std::string(strsignal(WTERMSIG(wstatus))) +
                         "); the file is malformed");
  if (!WIFEXITED(wstatus) || WEXITSTATUS(wstatus) != 0)
    return Status::error(path + ": the importer failed on this file (exit " + std::to_string(WEXITSTATUS(wstatus)) + ")");
  return decode(path, reply, mesh);
}

}  // namespace physface
