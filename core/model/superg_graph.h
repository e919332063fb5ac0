// The edges of the SuperG graph that GroupSuperGs groups (core/model/superg_set.h), for those that
// regroup elsewhere: the browser viewer stores them to regroup the parts at another tau_Hier with
// the same linkage, without a kNN search of its own.
#pragma once

#include <utility>
#include <vector>

#include "core/model/superg_set.h"

namespace sg {

// Each of `members` (SuperG ids) linked to its k nearest members by centre, as SuperG id pairs
// (a < b), sorted and distinct. Instances group the graph of all SuperGs; the parts of an instance
// group the graph of its members.
std::vector<std::pair<int, int>> SuperGGraphEdges(const SuperGSet& superg,
                                                  const std::vector<int>& members, int k);

}  // namespace sg
