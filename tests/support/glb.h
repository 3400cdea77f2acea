#pragma once
// A reader of .glb files for tests, independent of the writer: the header, the two chunks, the
// JSON and float/uint accessors (tightly packed, as glTF requires without byteStride).
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace physface::test {

struct Glb {
  std::uint32_t magic = 0, version = 0, length = 0;
  std::uint32_t json_length = 0, json_type = 0, bin_length = 0, bin_type = 0;
  std::size_t file_size = 0;
  nlohmann::json json;
  std::string bin;

  static std::uint32_t u32(const std::string& s, std::size_t at) {
    std::uint32_t v = 0;
    std::memcpy(&v, s.data() + at, 4);
    return v;
  }

  static Glb parse(const std::string& bytes) {
    Glb g;
    g.file_size = bytes.size();
    if (bytes.size() < 20) return g;
    g.magic = u32(bytes, 0);
    g.version = u32(bytes, 4);
    g.length = u32(bytes, 8);
    g.json_length = u32(bytes, 12);
    g.json_type = u32(bytes, 16);
    if (20 + std::size_t{g.json_length} > bytes.size()) return g;
    g.json = nlohmann::json::parse(bytes.substr(20, g.json_length));
    const std::size_t b = 20 + g.json_length;
    if (b + 8 <= bytes.size()) {
      g.bin_length = u32(bytes, b);
      g.bin_type = u32(bytes, b + 4);
      g.bin = bytes.substr(b + 8, g.bin_length);
    }
    return g;
  }

  static Glb read(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return parse(s.str());
  }

  // the accessor's components as doubles (float32 or uint32 data)
  std::vector<double> accessor(int index) const {
    const auto& a = json["accessors"][index];
    const auto& v = json["bufferViews"][a["bufferView"].get<int>()];
    const std::string type = a["type"];
    const int per = type == "SCALAR" ? 1 : type == "VEC3" ? 3 : type == "VEC4" ? 4 : 0;
    const std::size_t n = a["count"].get<std::size_t>() * static_cast<std::size_t>(per);
    const std::size_t offset = v["byteOffset"].get<std::size_t>();
    std::vector<double> out(n);
    for (std::size_t k = 0; k < n; ++k) {
      if (a["componentType"] == 5126) {
        float f;
        std::memcpy(&f, bin.data() + offset + 4 * k, 4);
        out[k] = f;
      } else {
        out[k] = u32(bin, offset + 4 * k);
      }
    }
    return out;
  }
};

}  // namespace physface::test
