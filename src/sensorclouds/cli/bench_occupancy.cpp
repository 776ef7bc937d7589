#include "sensorclouds/cli/bench_occupancy.hpp"

#include <algorithm>
#include <tuple>

namespace sc::cli {
namespace {

bool key_less(const ClassifiedVoxel& a, const ClassifiedVoxel& b) {
  return std::tie(a.z, a.y, a.x) < std::tie(b.z, b.y, b.x);
}
bool key_equal(const ClassifiedVoxel& a, const ClassifiedVoxel& b) {
  return a.x == b.x && a.y == b.y && a.z == b.z;
}

void sort_unique(std::vector<ClassifiedVoxel>& v) {
  std::stable_sort(v.begin(), v.end(), key_less);
  v.erase(std::unique(v.begin(), v.end(), key_equal), v.end());
}

}  // namespace

OccupancyAgreement compare_occupancy(std::vector<ClassifiedVoxel> ours,
                                     std::vector<ClassifiedVoxel> theirs) {
  sort_unique(ours);
  sort_unique(theirs);
  OccupancyAgreement a;
  std::size_t i = 0, j = 0;
  while (i < ours.size() && j < theirs.size()) {
    if (key_less(ours[i], theirs[j])) {
      ++a.only_ours;
      ++i;
    } else if (key_less(theirs[j], ours[i])) {
      ++a.only_theirs;
      ++j;
    } else {
      ++a.both;
      if (ours[i].occupied == theirs[j].occupied) {
        ++a.agree;
        ++(ours[i].occupied ? a.occupied_both : a.free_both);
      }
      ++i;
      ++j;
    }
  }
  a.only_ours += ours.size() - i;
  a.only_theirs += theirs.size() - j;
  return a;
}

}  // namespace sc::cli
