#include "physface/io/batch_io.h"

#include <toml++/toml.h>

#include <cmath>
#include <filesystem>
#include <set>
#include <sstream>

namespace physface {

namespace fs = std::filesystem;

namespace {

struct BatchError {
  std::string message;
};

Status read_batch(const std::string& path, const std::string& default_view, std::vector<BatchStill>* out) {
  toml::table root;
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw BatchError{path + ": is a directory, not a batch file"};
  try {
    root = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    std::ostringstream s;
    s << path << ":" << e.source().begin.line << ":" << e.source().begin.column << ": " << one_line(std::string(e.description()));
    throw BatchError{s.str()};
  }
  std::vector<BatchStill> stills;
  const toml::array* arr = root["still"].as_array();
  auto where = [&](const toml::node& n) {
    return path + ":" + std::to_string(n.source().begin.line) + ":" + std::to_string(n.source().begin.column);
  };
  for (const auto& [k, v] : root)
    if (k.str() != "still") throw BatchError{where(v) + ": " + std::string(k.str()) + ": unknown key (use [[still]] tables)"};
  if (!arr || arr->empty()) throw BatchError{path + ": no [[still]] entries"};
  std::set<std::string> names;
  for (const auto& node : *arr) {
    const toml::table* t = node.as_table();
    if (!t) throw BatchError{where(node) + ": still: expected a table"};
    BatchStill s;
    s.view = default_view;
    for (const auto& entry : *t) {
      // named, not bound: clang 14 (the fuzz build) cannot capture structured bindings
      const auto& k = entry.first;
      const toml::node& v = entry.second;
      const std::string key(k.str());
      auto strings = [&](const char* what) {
        std::vector<std::string> out;
        if (auto one = v.value<std::string>()) out.push_back(*one);
        else if (const toml::array* a = v.as_array())
          for (const auto& e : *a) {
            auto str = e.value<std::string>();
            if (!str) throw BatchError{where(v) + ": still." + key + ": expected " + what};
            out.push_back(*str);
          }
        else throw BatchError{where(v) + ": still." + key + ": expected " + what};
        return out;
      };
      Status st;
      if (key == "name") {
        auto n = v.value<std::string>();
        if (!n || n->empty() || n->find('/') != std::string::npos || *n == "." || *n == "..")
          throw BatchError{where(v) + ": still.name: expected a file-name-safe string"};
        // a NUL would cut the file name short (two names, one file); other control characters
        // make names that no listing shows as typed
        for (unsigned char ch : *n)
          if (ch < 0x20 || ch == 0x7f)
            throw BatchError{where(v) + ": still.name: contains a control character (code " + std::to_string(ch) + ")"};
        if (n->size() > 200) throw BatchError{where(v) + ": still.name: longer than 200 bytes"};
        s.name = *n;
      } else if (key == "view") {
        auto n = v.value<std::string>();
        if (!n) throw BatchError{where(v) + ": still.view: expected a string"};
        s.view = *n;
      } else if (key == "expression") {
        for (const auto& e : strings("NAME[:EMPHASIS] strings")) {
          ControlRequest::Expr x;
          if (!(st = parse_expression_arg(e, &x))) throw BatchError{where(v) + ": still.expression: " + st.message};
          s.request.expressions.push_back(x);
        }
      } else if (key == "au") {
        for (const auto& e : strings("N[:INTENSITY] strings")) {
          ControlRequest::Au x;
          if (!(st = parse_au_arg(e, &x))) throw BatchError{where(v) + ": still.au: " + st.message};
          s.request.aus.push_back(x);
        }
      } else if (key == "muscle") {
        for (const auto& e : strings("NAME=C strings")) {
          ControlRequest::Muscle x;
          if (!(st = parse_muscle_arg(e, &x))) throw BatchError{where(v) + ": still.muscle: " + st.message};
          s.request.muscles.push_back(x);
        }
      } else if (key == "jaw") {
        auto d = v.value<double>();
        if (!d) throw BatchError{where(v) + ": still.jaw: expected degrees"};
        if (!std::isfinite(*d)) throw BatchError{where(v) + ": still.jaw: must be a finite number of degrees"};
        s.request.jaw_deg = *d;
      } else {
        throw BatchError{where(v) + ": still." + key + ": unknown key (name, view, expression, au, muscle, jaw)"};
      }
    }
    if (s.name.empty()) throw BatchError{where(node) + ": still: needs a name"};
    if (!names.insert(s.name).second) throw BatchError{where(node) + ": still.name: '" + s.name + "' appears twice"};
    stills.push_back(std::move(s));
  }
  *out = std::move(stills);
  return Status::success();
}

}  // namespace

Status load_batch(const std::string& path, const std::string& default_view, std::vector<BatchStill>* stills) {
  try {
    return read_batch(path, default_view, stills);
  } catch (const BatchError& e) {
    return Status::error(one_line(e.message));  // names quoted from the file may hold line breaks
  }
}

}  // namespace physface
