// A strict OBJ reader: `v` and `f` statements; the format's other statements (vt, vn, g, o, s,
// usemtl, mtllib, l, curves and surfaces, ...) and comments ignored, and any other word refused (a
// mistyped `v` or `f` would silently drop its vertex or face). Every number must be a whole token,
// every corner index must name a vertex the file defines, and the text must be text (a NUL byte
// means this is not an OBJ file).
#include <charconv>
#include <cmath>

#include "physface/io/mesh_readers.h"
#include "text_words.h"

namespace physface {
namespace {

bool parse_real(std::string_view word, double* out) {
  const char* first = word.data();
  const char* last = word.data() + word.size();
  if (first != last && *first == '+') ++first;
  const auto r = std::from_chars(first, last, *out);
  if (r.ptr != last || first == last) return false;
  if (r.ec == std::errc::result_out_of_range) {
    *out = std::signbit(*out) ? -HUGE_VAL : HUGE_VAL;  // reported as not finite below, with the vertex named
    return true;
  }
  return r.ec == std::errc();
}

bool parse_int(std::string_view word, std::int64_t* out) {
  const char* first = word.data();
  const char* last = word.data() + word.size();
  if (first != last && *first == '+') ++first;
  const auto r = std::from_chars(first, last, *out);
  return r.ec == std::errc() && r.ptr == last && first != last;
}

// a face corner "i", "i/t", "i//n" or "i/t/n": the vertex index, the others only checked to be numbers
bool parse_corner(std::string_view word, std::int64_t* vertex) {
  const std::size_t slash = word.find('/');
  if (!parse_int(word.substr(0, slash), vertex)) return false;
  if (slash == std::string_view::npos) return true;
  std::string_view rest = word.substr(slash + 1);
  for (int part = 0; part < 2; ++part) {
    const std::size_t next = rest.find('/');
    const std::string_view field = rest.substr(0, next);
    std::int64_t ignored = 0;
    if (!field.empty() && !parse_int(field, &ignored)) return false;
    if (next == std::string_view::npos) return true;
    rest = rest.substr(next + 1);
  }
  return false;  // a fourth field
}

template <class F>
void for_each_line(std::string_view bytes, F&& f) {
  std::size_t pos = 0, line_no = 0;
  while (pos < bytes.size()) {
    const std::size_t end = bytes.find('\n', pos);
    const std::size_t stop = end == std::string_view::npos ? bytes.size() : end;
    if (!f(bytes.substr(pos, stop - pos), ++line_no)) return;
    pos = stop + 1;
  }
}

// the statements of the OBJ format (Wavefront's specification, appendix B1) that carry nothing a
// surface mesh needs
bool ignored_statement(std::string_view word) {
  static constexpr std::string_view kIgnored[] = {
      "vt", "vn", "vp", "l", "p", "o", "g", "s", "mg", "usemtl", "mtllib", "cstype", "deg", "bmat", "step",
      "curv", "curv2", "surf", "parm", "trim", "hole", "scrv", "sp", "end", "con", "bevel", "c_interp",
      "d_interp", "lod", "shadow_obj", "trace_obj", "ctech", "stech", "maplib", "usemap"};
  for (std::string_view k : kIgnored)
    if (word == k) return true;
  return word[0] == '#';
}

}  // namespace

Status parse_obj(std::string_view bytes, const std::string& source, RawMesh* mesh) {
  if (const std::size_t nul = bytes.find('\0'); nul != std::string_view::npos)
    return Status::error(source + ": byte " + std::to_string(nul) + " is NUL: this is binary data, not an OBJ text file");
  // first pass: how many vertices, so that a face's index is checked where it stands, with its line
  std::size_t n_vertex_lines = 0;
  std::vector<std::string_view> words;
  for_each_line(bytes, [&](std::string_view line, std::size_t) {
    split_words(line, &words);  // the same words as the second pass, so both count the same lines
    n_vertex_lines += !words.empty() && words[0] == "v";
    return true;
  });

  RawMesh out;
  out.positions.reserve(n_vertex_lines);
  Status status = Status::success();
  std::vector<std::int64_t> corners;
  for_each_line(bytes, [&](std::string_view line, std::size_t line_no) {
    split_words(line, &words);
    if (words.empty()) return true;
    auto fail = [&](const std::string& why) {
      status = Status::error(source + ":" + std::to_string(line_no) + ": " + why);
      return false;
    };
    if (words[0] == "v") {
      const std::size_t n = words.size() - 1;  // x y z, x y z w, or x y z r g b [a]
      if (n != 3 && n != 4 && n != 6 && n != 7)
        return fail("vertex " + std::to_string(out.positions.size()) + " has " + std::to_string(n) + " numbers (3 coordinates are needed)");
      std::array<double, 3> xyz{};
      for (std::size_t k = 1; k <= n; ++k) {
        double v = 0;
        if (!parse_real(words[k], &v))
          return fail("vertex " + std::to_string(out.positions.size()) + ": '" + printable(words[k]) + "' is not a number");
        if (k <= 3) xyz[k - 1] = v;
      }
      out.positions.push_back(xyz);
      return true;
    }
    if (words[0] == "f") {
      if (words.size() < 4) return fail("a face needs 3 or more corners, this one has " + std::to_string(words.size() - 1));
      corners.clear();
      for (std::size_t k = 1; k < words.size(); ++k) {
        std::int64_t i = 0;
        if (!parse_corner(words[k], &i)) return fail("face corner '" + printable(words[k]) + "' is not i, i/t, i//n or i/t/n");
        const auto defined = static_cast<std::int64_t>(out.positions.size());
        const std::int64_t index = i > 0 ? i - 1 : defined + i;  // negative: relative to the vertices so far
        const std::int64_t limit = i > 0 ? static_cast<std::int64_t>(n_vertex_lines) : defined;
        if (i == 0 || index < 0 || index >= limit)
          return fail("face corner " + printable(words[k]) + " names no vertex (the file defines " + std::to_string(n_vertex_lines) +
                      (i < 0 ? ", " + std::to_string(defined) + " so far)" : ")"));
        corners.push_back(index);
      }
      for (std::size_t k = 2; k < corners.size(); ++k)  // a polygon is split into a fan of triangles
        out.triangles.push_back({corners[0], corners[k - 1], corners[k]});
      return true;
    }
    if (!ignored_statement(words[0])) {
      std::string why = "'";  // appended, not "lit" + string: GCC 12's -Wrestrict false positive
      why += printable(words[0]);
      why += "' is not an OBJ statement";
      return fail(why);
    }
    return true;
  });
  if (!status) return status;
  if (out.positions.empty()) return Status::error(source + ": not an OBJ mesh (no 'v' vertex lines)");
  if (out.triangles.empty()) return Status::error(source + ": the OBJ file has no 'f' faces (a point cloud is not a surface)");
  *mesh = std::move(out);
  return Status::success();
}

}  // namespace physface
