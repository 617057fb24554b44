// The README's "Ten lines of C++", compiled as they stand (tools/embedding.sh checks that
// every code line of the README's block appears here, comments aside). Drop-in, no build system:
//   g++ -std=c++17 -I<nuc> -I/usr/include/eigen3 dropin.cpp -o dropin && ./dropin part.stl
// Writes path.csv in the working directory.
#include <cstdio>
#include <string>

#define NUC_IMPLEMENTATION            // in exactly one .cpp file of your project
#include "nuc.hpp"                     // needs Eigen 3.4 and nanoflann (header-only)

static int fail(const std::string& message) {
  std::fprintf(stderr, "dropin: %s\n", message.c_str());
  return 1;
}

static size_t poses = 0;
static void move_tool(const nuc::Vec3& position, const nuc::Vec3& normal) {
  // a robot interface would go here; the example only checks what it is given
  if (nuc::finite3(position) && std::abs(normal.norm() - 1.0) < 1e-9) ++poses;
}

static int run() {
nuc::Mesh mesh;
if (nuc::Status st = nuc::read_mesh("part.stl", mesh); !st) return fail(st.message);
nuc::Path path;
if (nuc::Status st = nuc::coverage_skeleton(mesh, nuc::SkeletonParams{}, path); !st) return fail(st.message);
for (const nuc::Waypoint& w : path.waypoints) move_tool(w.position, w.normal);   // mesh units, unit normal
nuc::write_path_csv("path.csv", path);
  std::printf("dropin: %zu waypoints, %zu valid poses, length %.6g\n", path.waypoints.size(), poses, path.length());
  return poses == path.waypoints.size() && poses > 0 ? 0 : 1;
}

int main() { return run(); }
