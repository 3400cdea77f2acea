#pragma once
#include <filesystem>
// Strict reading of TOML tables: every key must be known, every value of the right type and range;
// every error names file:line:column and the dotted key (toml++ keeps the source position of each node).
#include <toml++/toml.h>

#include <limits>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "physface/core/status.h"
#include "physface/core/types.h"

namespace physface {

struct TomlError {
  std::string message;
};

inline std::string toml_where(const std::string& file, const toml::source_region& src) {
  std::ostringstream s;
  s << file;
  if (src.begin.line > 0) s << ":" << src.begin.line << ":" << src.begin.column;
  return s.str();
}

/// Reads one table; call done() to reject keys nobody asked for.
class TomlTable {
 public:
  TomlTable(const std::string& file, const toml::table& table, std::string path)
      : file_(file), table_(table), path_(std::move(path)) {}

  const std::string& file() const { return file_; }
  std::string key_path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  std::string where(const toml::node& n) const { return toml_where(file_, n.source()); }
  [[noreturn]] void fail(const toml::node& n, const std::string& key, const std::string& what) const {
    throw TomlError{one_line(where(n) + ": " + key_path(key) + ": " + what)};  // names and values are quoted
  }
  [[noreturn]] void fail_table(const std::string& what) const {
    throw TomlError{one_line(toml_where(file_, table_.source()) + ": " + (path_.empty() ? "" : path_ + ": ") + what)};
  }

  bool has(const std::string& key) const { return table_.contains(key); }
  const toml::node* node(const std::string& key) {
    used_.insert(key);
    return table_.get(key);
  }

  Real real(const std::string& key, Real fallback, std::optional<Real> lo = {}, std::optional<Real> hi = {},
            bool lo_open = false) {
    const toml::node* n = node(key);
    if (!n) return fallback;
    Real v;
    if (auto f = n->value_exact<double>()) v = *f;
    else if (auto i = n->value_exact<int64_t>()) v = static_cast<Real>(*i);
    else fail(*n, key, std::string("expected a number, got ") + type_name(*n));
    check_range(*n, key, v, lo, hi, lo_open);
    return v;
  }
  Index integer(const std::string& key, Index fallback, std::optional<Real> lo = {}, std::optional<Real> hi = {}) {
    const toml::node* n = node(key);
    if (!n) return fallback;
    auto i = n->value_exact<int64_t>();
    if (!i) fail(*n, key, std::string("expected an integer, got ") + type_name(*n));
    check_range(*n, key, static_cast<Real>(*i), lo, hi, false);
    return checked_index(*n, key, *i);
  }
  /// An id as the index type, never wrapped: 4294967357 must not act as vertex 61.
  Index checked_index(const toml::node& n, const std::string& key, int64_t i) const {
    if (i < std::numeric_limits<Index>::min() || i > std::numeric_limits<Index>::max())
      fail(n, key, std::to_string(i) + " is out of range for an index (at most " +
                       std::to_string(std::numeric_limits<Index>::max()) + ")");
    return static_cast<Index>(i);
  }
  bool boolean(const std::string& key, bool fallback) {
    const toml::node* n = node(key);
    if (!n) return fallback;
    auto b = n->value_exact<bool>();
    if (!b) fail(*n, key, std::string("expected true or false, got ") + type_name(*n));
    return *b;
  }
  std::string string(const std::string& key, const std::string& fallback,
                     const std::vector<std::string>& allowed = {}) {
    const toml::node* n = node(key);
    if (!n) return fallback;
    auto s = n->value_exact<std::string>();
    if (!s) fail(*n, key, std::string("expected a string, got ") + type_name(*n));
    if (!allowed.empty()) {
      bool ok = false;
      for (const auto& a : allowed) ok = ok || a == *s;
      if (!ok) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        fail(*n, key, "'" + *s + "' is not one of: " + list);
      }
    }
    return *s;
  }
  Vec3 vec3(const std::string& key, const Vec3& fallback) {
    const toml::node* n = node(key);
    if (!n) return fallback;
    const toml::array* a = n->as_array();
    if (!a || a->size() != 3) fail(*n, key, "expected an array of three numbers");
    Vec3 v;
    for (int k = 0; k < 3; ++k) {
      const toml::node& e = *a->get(k);
      if (auto f = e.value_exact<double>()) v[k] = *f;
      else if (auto i = e.value_exact<int64_t>()) v[k] = static_cast<Real>(*i);
      else fail(*n, key, "expected an array of three numbers");
    }
    if (!v.allFinite()) fail(*n, key, "must be finite");
    return v;
  }
  std::vector<Index> index_list(const std::string& key) {
    const toml::node* n = node(key);
    std::vector<Index> out;
    if (!n) return out;
    const toml::array* a = n->as_array();
    if (!a) fail(*n, key, "expected an array of integers");
    for (const auto& e : *a) {
      auto i = e.value_exact<int64_t>();
      if (!i) fail(*n, key, "expected an array of integers");
      out.push_back(checked_index(e, key, *i));
    }
    return out;
  }
  /// A sub-table (may be absent: then an empty table).
  TomlTable sub(const std::string& key) {
    const toml::node* n = node(key);
    static const toml::table empty;
    if (!n) return TomlTable(file_, empty, key_path(key));
    const toml::table* t = n->as_table();
    if (!t) fail(*n, key, "expected a table");
    return TomlTable(file_, *t, key_path(key));
  }
  const toml::table& raw() const { return table_; }
  void mark_used(const std::string& key) { used_.insert(key); }

  /// Rejects unknown keys.
  void done() const {
    for (const auto& [k, v] : table_) {
      const std::string key(k.str());
      if (!used_.count(key)) throw TomlError{one_line(where(v) + ": " + key_path(key) + ": unknown key")};
    }
  }

 private:
  static const char* type_name(const toml::node& n) {
    switch (n.type()) {
      case toml::node_type::string: return "a string";
      case toml::node_type::integer: return "an integer";
      case toml::node_type::floating_point: return "a number";
      case toml::node_type::boolean: return "a boolean";
      case toml::node_type::array: return "an array";
      case toml::node_type::table: return "a table";
      default: return "a date/time";
    }
  }
  void check_range(const toml::node& n, const std::string& key, Real v, std::optional<Real> lo, std::optional<Real> hi,
                   bool lo_open) const {
    std::ostringstream msg;
    if (!std::isfinite(v)) fail(n, key, "must be finite");
    if (lo && (lo_open ? !(v > *lo) : !(v >= *lo))) {
      msg << v << " is out of range (must be " << (lo_open ? "> " : ">= ") << *lo << ")";
      fail(n, key, msg.str());
    }
    if (hi && !(v <= *hi)) {
      msg << v << " is out of range (must be <= " << *hi << ")";
      fail(n, key, msg.str());
    }
  }

  std::string file_;
  const toml::table& table_;
  std::string path_;
  std::set<std::string> used_;
};

/// Parses a TOML file; errors carry file:line:column.
inline Status parse_toml_file(const std::string& path, toml::table* out) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return Status::error(path + ": is a directory, not a TOML file");
  try {
    *out = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    std::ostringstream s;
    s << toml_where(path, e.source()) << ": " << one_line(std::string(e.description()));
    return Status::error(s.str());
  }
  return Status::success();
}

}  // namespace physface
