// C++ consumer of an installed nuc (find_package(nuc) -> nuc::nuc): the skeleton of a
// 4 x 4 grid of quads, checked for one visit per sub-facet.
#include <nuc.hpp>

#include <cstdio>
#include <set>
#include <utility>

int main() {
  nuc::Mesh mesh;
  for (int j = 0; j <= 4; ++j)
    for (int i = 0; i <= 4; ++i) mesh.add_vertex(nuc::Vec3(i, j, 0.05 * i * j));
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 4; ++i) mesh.add_face({j * 5 + i, j * 5 + i + 1, (j + 1) * 5 + i + 1, (j + 1) * 5 + i});
  nuc::Path path;
  const nuc::Status st = nuc::coverage_skeleton(mesh, nuc::SkeletonParams{}, path);
  if (!st) {
    std::fprintf(stderr, "consumer_cpp: %s\n", st.message.c_str());
    return 1;
  }
  std::set<std::pair<int, int>> seen;
  for (const nuc::Waypoint& w : path.waypoints) seen.insert({w.facet, w.corner});
  std::printf("consumer_cpp: nuc %s, %zu waypoints, %zu distinct sub-facets\n", NUC_VERSION_STRING,
              path.waypoints.size(), seen.size());
  return seen.size() == 64 && path.waypoints.size() == 64 ? 0 : 1;
}
