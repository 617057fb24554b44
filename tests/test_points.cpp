// PointTree (src/12_points.hpp): exact nearest neighbours against brute force, ties to the
// lowest index, agreement with nanoflann where there are no ties.
#include "testutil.hpp"
#if !defined(NUC_NO_NANOFLANN)
#include <nanoflann.hpp>
#endif

namespace {
using nuc::Index;
using nuc::Vec3;

Index brute(const std::vector<Vec3>& pts, const Vec3& q, double& best) {
  Index bi = -1;
  best = std::numeric_limits<double>::infinity();
  for (Index i = 0; i < Index(pts.size()); ++i) {
    const double dx = q.x() - pts[i].x(), dy = q.y() - pts[i].y(), dz = q.z() - pts[i].z();
    const double d = (dx * dx + dy * dy) + dz * dz;
    if (d < best) { best = d; bi = i; }
  }
  return bi;
}
}  // namespace

TEST_CASE("PointTree: empty, one point, exact nearest against brute force") {
  nuc::PointTree t;
  t.build({});
  double d = 0;
  CHECK(t.nearest(Vec3(1, 2, 3), &d) == -1);
  CHECK(std::isinf(d));
  t.build({Vec3(1, 1, 1)});
  CHECK(t.nearest(Vec3(5, 5, 5), &d) == 0);
  CHECK(d == doctest::Approx(48));
  nuc::Rng rng(42);
  for (int n : {2, 9, 100, 5000}) {
    std::vector<Vec3> pts(static_cast<size_t>(n));
    for (Vec3& p : pts) p = Vec3(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0, 0.01));  // flat: a hard case
    t.build(pts);
    for (int k = 0; k < 300; ++k) {
      const Vec3 q(rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5), rng.uniform(-1, 1));
      double bd, td;
      const Index bi = brute(pts, q, bd);
      CHECK(t.nearest(q, &td) == bi);
      CHECK(td == bd);
    }
  }
}

TEST_CASE("PointTree: ties go to the lowest index") {
  // a regular grid has many equidistant points, and duplicates tie exactly
  std::vector<Vec3> pts;
  for (int z = 0; z < 4; ++z)
    for (int y = 0; y < 10; ++y)
      for (int x = 0; x < 10; ++x) pts.push_back(Vec3(x, y, z));
  const size_t n = pts.size();
  for (size_t i = 0; i < n; i += 7) pts.push_back(pts[i]);  // duplicates with higher indices
  nuc::PointTree t;
  t.build(pts);
  for (int y = 0; y < 10; ++y)
    for (int x = 0; x < 10; ++x) {
      const Vec3 q(x + 0.5, y + 0.5, 1.5);  // 8 grid points at the same distance
      double bd;
      const Index bi = brute(pts, q, bd);  // strict < keeps the first = lowest index
      CHECK(t.nearest(q) == bi);
      CHECK(t.nearest(pts[size_t(y * 10 + x)]) == Index(y * 10 + x));  // the original, not its duplicate
    }
}

#if !defined(NUC_NO_NANOFLANN)
namespace {
struct Cloud {
  std::vector<Vec3> pts;
  size_t kdtree_get_point_count() const { return pts.size(); }
  double kdtree_get_pt(size_t i, size_t d) const { return pts[i][int(d)]; }
  template <class B> bool kdtree_get_bbox(B&) const { return false; }
};
}  // namespace
TEST_CASE("PointTree: the same neighbours as nanoflann (no ties)") {
  using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Cloud>, Cloud, 3, uint32_t>;
  nuc::Rng rng(7);
  Cloud c;
  for (int i = 0; i < 3000; ++i) c.pts.push_back(Vec3(rng.uniform(), rng.uniform(), rng.uniform()));
  Tree kd(3, c, nanoflann::KDTreeSingleIndexAdaptorParams(8));
  kd.buildIndex();
  nuc::PointTree t;
  t.build(c.pts);
  for (int k = 0; k < 2000; ++k) {
    const Vec3 q(rng.uniform(-0.2, 1.2), rng.uniform(-0.2, 1.2), rng.uniform(-0.2, 1.2));
    uint32_t idx = 0;
    double d2 = 0;
    nanoflann::KNNResultSet<double, uint32_t> rs(1);
    rs.init(&idx, &d2);
    kd.findNeighbors(rs, q.data(), nanoflann::SearchParams());
    double td;
    CHECK(t.nearest(q, &td) == Index(idx));
    CHECK(td == d2);
  }
}
#endif
