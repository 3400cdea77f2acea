#pragma once
// "Did you mean ...?" for names a user typed: the known names nearest by edit distance
// (Levenshtein, case-insensitive), so a typo gets the right name back instead of a list of all.
#include <algorithm>
#include <cctype>
#include <string>
#include <vector>

namespace physface {

/// Edit distance between a and b (insertions, deletions, substitutions), ignoring case.
inline std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      const bool same = std::tolower(static_cast<unsigned char>(a[i - 1])) == std::tolower(static_cast<unsigned char>(b[j - 1]));
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (same ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

/// The candidates nearest to `query`, if they are near enough to be a typo (at most a third of
/// the query's length, at least 1, at most 3 edits); several only when they tie.
inline std::vector<std::string> nearest_names(const std::string& query, const std::vector<std::string>& candidates) {
  const std::size_t limit = std::clamp<std::size_t>(query.size() / 3, 1, 3);
  std::size_t best = limit + 1;
  std::vector<std::string> out;
  for (const std::string& c : candidates) {
    const std::size_t d = edit_distance(query, c);
    if (d < best) {
      best = d;
      out.assign(1, c);
    } else if (d == best && d <= limit) {
      out.push_back(c);
    }
  }
  return best <= limit ? out : std::vector<std::string>{};
}

/// "; did you mean 'x'?" (or "'x' or 'y'"), or "" when nothing is near. A name that only lacks its
/// side gets both sides: "zygomatic_major" -> "'zygomatic_major_left' or 'zygomatic_major_right'".
inline std::string did_you_mean(const std::string& query, const std::vector<std::string>& candidates,
                                const std::string& quote = "'") {
  std::vector<std::string> near;
  for (const char* side : {"_left", "_right"})
    if (std::find(candidates.begin(), candidates.end(), query + side) != candidates.end()) near.push_back(query + side);
  if (near.size() < 2) near = nearest_names(query, candidates);
  if (near.empty()) return "";
  std::string s = "; did you mean ";
  for (std::size_t k = 0; k < near.size() && k < 3; ++k) s += (k ? " or " : "") + quote + near[k] + quote;
  return s + "?";
}

}  // namespace physface
