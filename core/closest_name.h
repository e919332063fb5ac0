// The "did you mean" of an unknown name: the candidate nearest by edit distance, when it is near
// enough to be a likely typo (at most 2 edits, or a fifth of the name's length).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace sg {

// Levenshtein distance: insertions, deletions and substitutions of one character each cost 1.
size_t EditDistance(const std::string& a, const std::string& b);

// The nearest candidate within the threshold above, or "" when none is.
std::string ClosestName(const std::string& name, const std::vector<std::string>& candidates);

}  // namespace sg
