// A strict PLY reader (ascii and binary, format 1.0). Hostile files are the design case: the header
// is bounded, every element count is checked against the bytes left before anything is allocated,
// ascii rows must hold exactly the values the header declares, and nothing follows the last element.
#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <optional>

#include "checked_size.h"
#include "text_words.h"
#include "physface/io/mesh_readers.h"

namespace physface {
namespace {

enum class Format { ascii, binary_le, binary_be };

enum class Scalar { i8, u8, i16, u16, i32, u32, f32, f64 };

std::optional<Scalar> scalar_named(std::string_view name) {
  if (name == "char" || name == "int8") return Scalar::i8;
  if (name == "uchar" || name == "uint8") return Scalar::u8;
  if (name == "short" || name == "int16") return Scalar::i16;
  if (name == "ushort" || name == "uint16") return Scalar::u16;
  if (name == "int" || name == "int32") return Scalar::i32;
  if (name == "uint" || name == "uint32") return Scalar::u32;
  if (name == "float" || name == "float32") return Scalar::f32;
  if (name == "double" || name == "float64") return Scalar::f64;
  return std::nullopt;
}

std::size_t scalar_size(Scalar s) {
  switch (s) {
    case Scalar::i8: case Scalar::u8: return 1;
    case Scalar::i16: case Scalar::u16: return 2;
    case Scalar::i32: case Scalar::u32: case Scalar::f32: return 4;
    case Scalar::f64: return 8;
  }
  return 0;
}

bool is_integer(Scalar s) { return s != Scalar::f32 && s != Scalar::f64; }

struct Property {
  std::string name;
  Scalar type = Scalar::f32;
  bool is_list = false;
  Scalar count_type = Scalar::u8;  // lists only
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> properties;
};

// the reader's cursor over the file, with the line number for ascii messages
struct Cursor {
  std::string_view bytes;
  std::size_t pos = 0;
  std::size_t line = 0;  // 1-based number of the line last returned

  bool next_line(std::string_view* out) {
    if (pos >= bytes.size()) return false;
    const std::size_t end = bytes.find('\n', pos);
    const std::size_t stop = end == std::string_view::npos ? bytes.size() : end;
    *out = bytes.substr(pos, stop - pos);
    pos = end == std::string_view::npos ? bytes.size() : end + 1;
    ++line;
    return true;
  }
  std::size_t left() const { return bytes.size() - pos; }
};

// reads one binary scalar at the cursor as a double (integers of all PLY widths are exact in a double)
double read_binary(const char* p, Scalar type, bool big_endian) {
  unsigned char raw[8];
  const std::size_t n = scalar_size(type);
  std::memcpy(raw, p, n);
  if (big_endian) std::reverse(raw, raw + n);
  switch (type) {
    case Scalar::i8: { std::int8_t v; std::memcpy(&v, raw, 1); return v; }
    case Scalar::u8: return raw[0];
    case Scalar::i16: { std::int16_t v; std::memcpy(&v, raw, 2); return v; }
    case Scalar::u16: { std::uint16_t v; std::memcpy(&v, raw, 2); return v; }
    case Scalar::i32: { std::int32_t v; std::memcpy(&v, raw, 4); return v; }
    case Scalar::u32: { std::uint32_t v; std::memcpy(&v, raw, 4); return v; }
    case Scalar::f32: { float v; std::memcpy(&v, raw, 4); return v; }
    case Scalar::f64: { double v; std::memcpy(&v, raw, 8); return v; }
  }
  return 0;
}

// parses one ascii value of the declared type; the whole token must be the number
bool parse_ascii(std::string_view word, Scalar type, double* out) {
  const char* first = word.data();
  const char* last = word.data() + word.size();
  if (first != last && *first == '+') ++first;  // from_chars refuses a leading '+', which C writers may emit
  if (is_integer(type)) {
    std::int64_t v = 0;
    const auto r = std::from_chars(first, last, v);
    if (r.ec != std::errc() || r.ptr != last) return false;
    *out = static_cast<double>(v);
    return true;
  }
  double v = 0;
  const auto r = std::from_chars(first, last, v);
  if (r.ptr != last) return false;
  if (r.ec == std::errc::result_out_of_range) v = std::copysign(HUGE_VAL, v == 0 ? 1.0 : v);
  else if (r.ec != std::errc()) return false;
  *out = v;
  return true;
}

// an integer value fits its declared PLY type (a list count of type uchar cannot be 300)
bool fits(double v, Scalar type) {
  switch (type) {
    case Scalar::i8: return v >= -128 && v <= 127;
    case Scalar::u8: return v >= 0 && v <= 255;
    case Scalar::i16: return v >= -32768 && v <= 32767;
    case Scalar::u16: return v >= 0 && v <= 65535;
    case Scalar::i32: return v >= -2147483648.0 && v <= 2147483647.0;
    case Scalar::u32: return v >= 0 && v <= 4294967295.0;
    default: return true;
  }
}

struct Header {
  Format format = Format::ascii;
  std::vector<Element> elements;
};

Status parse_header(Cursor& cur, const std::string& source, Header* header) {
  auto fail = [&](const std::string& why) {
    return Status::error(source + ":" + std::to_string(cur.line) + ": " + why);
  };
  // a real header is a few hundred bytes; a bound keeps a file of one endless comment from being scanned
  constexpr std::size_t kMaxHeaderBytes = 1 << 16;
  std::string_view line;
  if (!cur.next_line(&line) || split_words(line) != std::vector<std::string_view>{"ply"})
    return Status::error(source + ": not a PLY file (the first line is not 'ply')");
  bool have_format = false;
  while (true) {
    if (cur.pos > kMaxHeaderBytes) return fail("the header is longer than 64 KiB (no 'end_header')");
    if (!cur.next_line(&line)) return fail("the file ends inside the header (no 'end_header')");
    if (line.find('\0') != std::string_view::npos) return fail("the header holds a NUL byte");
    const auto w = split_words(line);
    if (w.empty()) continue;
    if (w[0] == "comment" || w[0] == "obj_info") continue;
    if (w[0] == "end_header") {
      if (w.size() != 1) return fail("'end_header' is followed by other words");
      break;
    }
    if (w[0] == "format") {
      if (have_format) return fail("a second 'format' line");
      if (w.size() != 3) return fail("the format line must be 'format ascii|binary_little_endian|binary_big_endian 1.0'");
      if (w[1] == "ascii") header->format = Format::ascii;
      else if (w[1] == "binary_little_endian") header->format = Format::binary_le;
      else if (w[1] == "binary_big_endian") header->format = Format::binary_be;
      else return fail("unknown format '" + printable(w[1]) + "'");
      if (w[2] != "1.0") return fail("unsupported PLY version '" + printable(w[2]) + "' (1.0 is read)");
      have_format = true;
      continue;
    }
    if (w[0] == "element") {
      if (w.size() != 3) return fail("an element line must be 'element NAME COUNT'");
      Element e;
      e.name = printable(w[1], 1000);  // names are only compared and printed
      const auto r = std::from_chars(w[2].data(), w[2].data() + w[2].size(), e.count);
      if (r.ec != std::errc() || r.ptr != w[2].data() + w[2].size())
        return fail("element '" + e.name + "' has count '" + printable(w[2]) + "', not a whole number");
      for (const Element& other : header->elements)
        if (other.name == e.name) return fail("a second element named '" + e.name + "'");
      header->elements.push_back(std::move(e));
      continue;
    }
    if (w[0] == "property") {
      if (header->elements.empty()) return fail("a property before any element");
      Property p;
      if (w.size() == 5 && w[1] == "list") {
        const auto ct = scalar_named(w[2]), it = scalar_named(w[3]);
        if (!ct || !it) return fail("unknown type in list property '" + printable(w[4]) + "'");
        if (!is_integer(*ct)) return fail("list property '" + printable(w[4]) + "' has a non-integer count type");
        p.is_list = true;
        p.count_type = *ct;
        p.type = *it;
        p.name = printable(w[4], 1000);
      } else if (w.size() == 3) {
        const auto t = scalar_named(w[1]);
        if (!t) return fail("unknown type '" + printable(w[1]) + "' of property '" + printable(w[2]) + "'");
        p.type = *t;
        p.name = printable(w[2], 1000);
      } else {
        return fail("a property line must be 'property TYPE NAME' or 'property list COUNT_TYPE TYPE NAME'");
      }
      for (const Property& other : header->elements.back().properties)
        if (other.name == p.name) return fail("element '" + header->elements.back().name + "' declares '" + p.name + "' twice");
      header->elements.back().properties.push_back(std::move(p));
      continue;
    }
    return fail("unknown header line '" + printable(w[0]) + "'");
  }
  if (!have_format) return Status::error(source + ": the PLY header has no 'format' line");
  return Status::success();
}

// where the reader finds the mesh in the elements
struct Layout {
  int vertex = -1, face = -1;            // element indices
  int x = -1, y = -1, z = -1;            // property indices in the vertex element
  int corners = -1;                      // list property in the face element
};

Status find_layout(const Header& h, const std::string& source, Layout* out) {
  for (std::size_t e = 0; e < h.elements.size(); ++e) {
    if (h.elements[e].name == "vertex") out->vertex = static_cast<int>(e);
    if (h.elements[e].name == "face") out->face = static_cast<int>(e);
  }
  if (out->vertex < 0) return Status::error(source + ": the PLY header declares no 'vertex' element");
  if (out->face < 0) return Status::error(source + ": the PLY header declares no 'face' element (a point cloud is not a surface)");
  const Element& v = h.elements[static_cast<std::size_t>(out->vertex)];
  for (std::size_t p = 0; p < v.properties.size(); ++p) {
    int* slot = v.properties[p].name == "x" ? &out->x : v.properties[p].name == "y" ? &out->y
              : v.properties[p].name == "z" ? &out->z : nullptr;
    if (!slot) continue;
    if (v.properties[p].is_list) return Status::error(source + ": vertex property '" + v.properties[p].name + "' is a list");
    *slot = static_cast<int>(p);
  }
  if (out->x < 0 || out->y < 0 || out->z < 0)
    return Status::error(source + ": the vertex element lacks one of the properties x, y, z");
  const Element& f = h.elements[static_cast<std::size_t>(out->face)];
  for (std::size_t p = 0; p < f.properties.size(); ++p)
    if (f.properties[p].name == "vertex_indices" || f.properties[p].name == "vertex_index") {
      if (!f.properties[p].is_list || !is_integer(f.properties[p].type))
        return Status::error(source + ": face property '" + f.properties[p].name + "' must be a list of integers");
      out->corners = static_cast<int>(p);
    }
  if (out->corners < 0) return Status::error(source + ": the face element has no 'vertex_indices' list");
  return Status::success();
}

// the least bytes one instance of the element can take, so that a count can be checked against the file
std::size_t min_instance_bytes(const Element& e, Format format) {
  std::size_t n = 0;
  for (const Property& p : e.properties)
    n += format == Format::ascii ? 2 : scalar_size(p.is_list ? p.count_type : p.type);  // "0 " per ascii value
  return std::max<std::size_t>(n, 1);
}

}  // namespace

Status parse_ply(std::string_view bytes, const std::string& source, RawMesh* mesh) {
  Cursor cur{bytes};
  Header header;
  if (Status s = parse_header(cur, source, &header); !s) return s;
  Layout layout;
  if (Status s = find_layout(header, source, &layout); !s) return s;

  // every count against the bytes left: a header that promises a billion rows is refused before any allocation
  std::size_t least = 0;
  for (const Element& e : header.elements) {
    std::size_t need = 0;
    if (!checked_mul(static_cast<std::size_t>(std::min<std::uint64_t>(e.count, SIZE_MAX)), min_instance_bytes(e, header.format), &need) ||
        !checked_add(least, need, &least) || least > cur.left())
      return Status::error(source + ": the header declares " + std::to_string(e.count) + " '" + e.name +
                           "' elements, more than the " + std::to_string(cur.left()) + " bytes after the header can hold");
  }

  RawMesh out;
  const Element& vertex_element = header.elements[static_cast<std::size_t>(layout.vertex)];
  const Element& face_element = header.elements[static_cast<std::size_t>(layout.face)];
  out.positions.reserve(static_cast<std::size_t>(vertex_element.count));
  out.triangles.reserve(static_cast<std::size_t>(face_element.count));
  std::vector<double> values;  // one instance's values, lists flattened with their counts

  const bool big = header.format == Format::binary_be;
  for (std::size_t e = 0; e < header.elements.size(); ++e) {
    const Element& el = header.elements[e];
    const bool is_vertex = static_cast<int>(e) == layout.vertex, is_face = static_cast<int>(e) == layout.face;
    for (std::uint64_t i = 0; i < el.count; ++i) {
      values.clear();
      auto where = [&]() {
        return header.format == Format::ascii ? source + ":" + std::to_string(cur.line)
                                              : source + ": byte " + std::to_string(cur.pos);
      };
      auto what = [&]() { return el.name + " " + std::to_string(i); };
      if (header.format == Format::ascii) {
        std::string_view line;
        std::vector<std::string_view> words;
        do {  // blank lines between rows are tolerated
          if (!cur.next_line(&line))
            return Status::error(source + ": the file ends at " + what() + "; the header declares " +
                                 std::to_string(el.count) + " '" + el.name + "' elements");
          words = split_words(line);
        } while (words.empty());
        std::size_t w = 0;
        for (const Property& p : el.properties) {
          if (!p.is_list) {
            double v = 0;
            if (w >= words.size()) return Status::error(where() + ": " + what() + " has " + std::to_string(words.size()) + " values, fewer than the header declares");
            if (!parse_ascii(words[w], p.type, &v) || (is_integer(p.type) && !fits(v, p.type)))
              return Status::error(where() + ": " + what() + ": '" + printable(words[w]) + "' is not a valid " + p.name);
            values.push_back(v);
            ++w;
            continue;
          }
          double count = 0;
          if (w >= words.size() || !parse_ascii(words[w], p.count_type, &count) || !fits(count, p.count_type) || count < 0)
            return Status::error(where() + ": " + what() + ": the count of list '" + p.name + "' is missing or invalid");
          ++w;
          if (count > static_cast<double>(words.size() - w))
            return Status::error(where() + ": " + what() + ": list '" + p.name + "' declares " + std::to_string(static_cast<long long>(count)) +
                                 " entries, the row holds " + std::to_string(words.size() - w));
          values.push_back(count);
          for (std::size_t k = 0; k < static_cast<std::size_t>(count); ++k, ++w) {
            double v = 0;
            if (!parse_ascii(words[w], p.type, &v) || (is_integer(p.type) && !fits(v, p.type)))
              return Status::error(where() + ": " + what() + ": '" + printable(words[w]) + "' in list '" + p.name + "' is not valid");
            values.push_back(v);
          }
        }
        if (w != words.size())
          return Status::error(where() + ": " + what() + " has " + std::to_string(words.size()) + " values, the header declares " +
                               std::to_string(w) + " (is a row missing or extra?)");
      } else {
        for (const Property& p : el.properties) {
          const Scalar first = p.is_list ? p.count_type : p.type;
          if (cur.left() < scalar_size(first))
            return Status::error(source + ": the file ends inside " + what() + "; the header declares " +
                                 std::to_string(el.count) + " '" + el.name + "' elements");
          const double v = read_binary(bytes.data() + cur.pos, first, big);
          cur.pos += scalar_size(first);
          values.push_back(v);
          if (!p.is_list) continue;
          std::size_t need = 0;
          if (v < 0 || !checked_mul(static_cast<std::size_t>(v), scalar_size(p.type), &need) || need > cur.left())
            return Status::error(where() + ": " + what() + ": list '" + p.name + "' declares " + std::to_string(static_cast<long long>(v)) +
                                 " entries, more than the file holds");
          for (std::size_t k = 0; k < static_cast<std::size_t>(v); ++k) {
            values.push_back(read_binary(bytes.data() + cur.pos, p.type, big));
            cur.pos += scalar_size(p.type);
          }
        }
      }
      if (!is_vertex && !is_face) continue;
      // values are laid out property by property, each list as its count and then its entries
      std::array<double, 3> xyz{};
      std::size_t at = 0;
      for (std::size_t p = 0; p < el.properties.size(); ++p) {
        const Property& prop = el.properties[p];
        const int pi = static_cast<int>(p);
        if (is_vertex && !prop.is_list) {
          if (pi == layout.x) xyz[0] = values[at];
          if (pi == layout.y) xyz[1] = values[at];
          if (pi == layout.z) xyz[2] = values[at];
        }
        if (is_face && pi == layout.corners) {
          const auto n = static_cast<std::size_t>(values[at]);
          if (n < 3) return Status::error(where() + ": face " + std::to_string(i) + " has " + std::to_string(n) + " corners (3 or more make a face)");
          for (std::size_t k = 1; k <= n; ++k) {
            const double c = values[at + k];
            if (c < 0 || c >= static_cast<double>(vertex_element.count))
              return Status::error(where() + ": face " + std::to_string(i) + " refers to vertex " + std::to_string(static_cast<long long>(c)) +
                                   ", outside 0.." + std::to_string(static_cast<long long>(vertex_element.count) - 1));
          }
          for (std::size_t k = 2; k < n; ++k)  // a polygon is split into a fan of triangles
            out.triangles.push_back({static_cast<std::int64_t>(values[at + 1]), static_cast<std::int64_t>(values[at + k]),
                                     static_cast<std::int64_t>(values[at + k + 1])});
        }
        at += prop.is_list ? 1 + static_cast<std::size_t>(values[at]) : 1;
      }
      if (is_vertex) out.positions.push_back(xyz);
    }
  }
  // nothing may follow the last element but white space (a truncated-then-appended file is refused)
  for (std::size_t p = cur.pos; p < bytes.size(); ++p)
    if (bytes[p] != ' ' && bytes[p] != '\n' && bytes[p] != '\r' && bytes[p] != '\t')
      return Status::error(source + (header.format == Format::ascii ? ":" + std::to_string(cur.line + 1) : ": byte " + std::to_string(p)) +
                           ": data after the last element the header declares (" + std::to_string(bytes.size() - p) + " bytes)");
  *mesh = std::move(out);
  return Status::success();
}

}  // namespace physface
