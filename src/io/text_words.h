#pragma once
// The white-space separated words of one line of a text mesh file (PLY ascii, OBJ); '\r' counts as
// white space, so files with Windows line ends read the same.
#include <string>
#include <string_view>
#include <vector>

namespace physface {

inline void split_words(std::string_view line, std::vector<std::string_view>* words) {
  words->clear();
  std::size_t i = 0;
  auto space = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; };
  while (i < line.size()) {
    while (i < line.size() && space(line[i])) ++i;
    const std::size_t start = i;
    while (i < line.size() && !space(line[i])) ++i;
    if (i > start) words->push_back(line.substr(start, i - start));
  }
}

inline std::vector<std::string_view> split_words(std::string_view line) {
  std::vector<std::string_view> words;
  split_words(line, &words);
  return words;
}

}  // namespace physface

namespace physface {

/// A word from a file as it may appear in a one-line message: control bytes as \xNN, long words cut.
inline std::string printable(std::string_view word, std::size_t max_chars = 40) {
  std::string out;
  for (std::size_t i = 0; i < word.size() && i < max_chars; ++i) {
    const auto c = static_cast<unsigned char>(word[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      static const char* hex = "0123456789abcdef";
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    }
  }
  if (word.size() > max_chars) out += "...";
  return out;
}

}  // namespace physface
