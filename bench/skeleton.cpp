// bench/skeleton: time of the coverage skeleton (validation + adjacency + tree + walk)
// on wavy triangle grids of 10k..1M triangles; sub-facets per second and the log-log
// slope of time against size. Run through bench/skeleton (the script).
#define NUC_IMPLEMENTATION
#include "nuc.hpp"

#include <ctime>
#include <cstdio>

static nuc::Mesh wavy_grid(int n) {
  nuc::Mesh m;
  m.positions.reserve(size_t(n + 1) * (n + 1));
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const double x = double(i) / n, y = double(j) / n;
      m.add_vertex(nuc::Vec3(x, y, 0.1 * std::sin(6 * x) * std::cos(5 * y)));
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const nuc::Index a = j * (n + 1) + i, b = a + 1, c = a + n + 2, d = a + n + 1;
      m.add_face({a, b, c});
      m.add_face({a, c, d});
    }
  return m;
}

// Process CPU time, best of reps: the machines are shared, and CPU time is what the
// skeleton costs us; wall time would mostly measure the neighbours.
static double cpu_now() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}
static double seconds(const std::function<void()>& f, int reps) {
  double best = 1e300;
  for (int r = 0; r < reps; ++r) {
    const double t0 = cpu_now();
    f();
    best = std::min(best, cpu_now() - t0);
  }
  return best;
}

int main() {
  std::printf("CPU seconds, best of 3-5 runs, one thread.\n\n| triangles | sub-facets | validate s | skeleton s (total) | Msub-facets/s | strategy |\n");
  std::printf("|---:|---:|---:|---:|---:|---|\n");
  for (auto strat : {nuc::SkeletonStrategy::paper, nuc::SkeletonStrategy::breadth_first}) {
    std::vector<double> lx, ly;
    for (int n : {71, 123, 224, 388, 708}) {  // 2 n^2 = 10k, 30k, 100k, 300k, 1M triangles
      const nuc::Mesh m = wavy_grid(n);
      nuc::Path path;
      nuc::SkeletonParams p;
      p.strategy = strat;
      bool ok = true;
      const int reps = m.num_faces() > 300000 ? 3 : 5;
      const double tv = seconds([&] { ok &= nuc::validate(m).ok(); }, reps);
      const double ts = seconds([&] { ok &= nuc::coverage_skeleton(m, p, path).ok(); }, reps);
      if (!ok || path.size() != m.num_halfedges()) { std::printf("FAILED\n"); return 1; }
      std::printf("| %d | %d | %.4f | %.4f | %.2f | %s |\n", m.num_faces(), path.size(), tv, ts, path.size() / ts / 1e6,
                  nuc::strategy_name(strat));
      lx.push_back(std::log(double(m.num_faces())));
      ly.push_back(std::log(ts));
    }
    double mx = 0, my = 0;
    for (size_t i = 0; i < lx.size(); ++i) { mx += lx[i]; my += ly[i]; }
    mx /= lx.size(); my /= ly.size();
    double sxy = 0, sxx = 0;
    for (size_t i = 0; i < lx.size(); ++i) { sxy += (lx[i] - mx) * (ly[i] - my); sxx += (lx[i] - mx) * (lx[i] - mx); }
    std::printf("\nlog-log slope of time vs triangles (%s): %.3f (target <= 1.1)\n\n", nuc::strategy_name(strat), sxy / sxx);
  }
  std::printf("Paper, Table I (another machine, skeleton step): 12,475 facets 1.21 s; 17,977 facets 2.23 s; 21,301 facets 3.14 s.\n");
  std::printf("Target: >= 5 Msub-facets/s up to 1M triangles.\n");
  return 0;
}
