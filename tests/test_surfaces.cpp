// Surfaces: analytic height fields (saddles, wok), mesh surfaces, the built-in bunny.
#include "testutil.hpp"
#include <cstdio>
#include <fstream>
#include <sstream>

using namespace nuc;

namespace {

const double kPi = 3.14159265358979323846;

// Brute-force closest point on a height field: a grid over the domain (and its rim),
// then a shrinking local search clamped to the domain.
Vec2 brute_closest(const HeightFieldSurface& s, const Vec3& q) {
  const double a = s.half_width();
  const bool disc = s.domain() == HeightFieldSurface::Domain::disc;
  auto project = [&](Vec2 uv) {
    if (disc) { const double r = uv.norm(); if (r > a) uv *= a / r; }
    else uv = uv.cwiseMax(Vec2(-a, -a)).cwiseMin(Vec2(a, a));
    return uv;
  };
  auto d2 = [&](const Vec2& uv) {
    const double z = s.jet(uv.x(), uv.y()).f;
    return (uv.x() - q.x()) * (uv.x() - q.x()) + (uv.y() - q.y()) * (uv.y() - q.y()) + (z - q.z()) * (z - q.z());
  };
  Vec2 best(0, 0);
  double bd = d2(best);
  const int n = 120;
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j) {
      const Vec2 uv = project(Vec2(-a + 2 * a * i / n, -a + 2 * a * j / n));
      const double d = d2(uv);
      if (d < bd) { bd = d; best = uv; }
    }
  if (disc)
    for (int i = 0; i < 2000; ++i) {
      const Vec2 uv(a * std::cos(2 * kPi * i / 2000), a * std::sin(2 * kPi * i / 2000));
      const double d = d2(uv);
      if (d < bd) { bd = d; best = uv; }
    }
  double w = 4 * a / n;
  for (int it = 0; it < 70; ++it, w *= 0.6) {
    Vec2 nb = best;
    for (int i = -3; i <= 3; ++i)
      for (int j = -3; j <= 3; ++j) {
        const Vec2 uv = project(best + Vec2(w * i / 3, w * j / 3));
        const double d = d2(uv);
        if (d < bd) { bd = d; nb = uv; }
      }
    best = nb;
  }
  return best;
}

void check_closest_points(const HeightFieldSurface& s, uint64_t seed, int n) {
  Rng rng(seed);
  const double a = s.half_width();
  for (int i = 0; i < n; ++i) {
    // a base point in a slightly enlarged domain, lifted, offset along the normal and jittered
    const Vec2 uv(rng.uniform(-1.25 * a, 1.25 * a), rng.uniform(-1.25 * a, 1.25 * a));
    const SurfacePoint b = s.eval(uv);
    const Vec3 q = b.position + rng.uniform(-0.03, 0.03) * b.normal +
                   Vec3(rng.uniform(-0.01, 0.01), rng.uniform(-0.01, 0.01), rng.uniform(-0.01, 0.01));
    const SurfacePoint f = s.closest_point(q);
    const Vec2 bu = brute_closest(s, q);
    const double df = (f.position - q).norm(), db = (s.eval(bu).position - q).norm();
    INFO("query " << q.transpose() << " fast " << f.uv.transpose() << " brute " << bu.transpose());
    CHECK(s.chart_contains(f.uv));
    CHECK(df <= db + 1e-9);
    CHECK(std::abs(df - db) < 1e-8);
    // the foot point is on the surface with the surface's normal
    CHECK((f.position - s.eval(f.uv).position).norm() < 1e-14);
    CHECK(std::abs(f.normal.norm() - 1) < 1e-12);
  }
}

// Area of a cell [x0,x1]x[y0,y1] of a height field (midpoint rule, 48 x 48).
double cell_area(const HeightFieldSurface& s, double x0, double x1, double y0, double y1, bool disc_mask = false) {
  const int n = disc_mask ? 200 : 48;
  double sum = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double x = x0 + (x1 - x0) * (i + 0.5) / n, y = y0 + (y1 - y0) * (j + 0.5) / n;
      if (disc_mask && x * x + y * y > s.half_width() * s.half_width()) continue;
      const auto J = s.jet(x, y);
      sum += std::sqrt(1 + J.fx * J.fx + J.fy * J.fy);
    }
  return sum * (x1 - x0) * (y1 - y0) / (double(n) * n);
}

double chi2(const std::vector<double>& observed, const std::vector<double>& expected) {
  double c = 0;
  for (size_t i = 0; i < observed.size(); ++i) c += (observed[i] - expected[i]) * (observed[i] - expected[i]) / expected[i];
  return c;
}

Topology topo_of(const Mesh& m) {
  Adjacency adj;
  REQUIRE(build_adjacency(m, adj).ok());
  return compute_topology(m, adj);
}

}  // namespace

TEST_SUITE("surfaces") {

TEST_CASE("saddle and wok: closest point equals brute force, also past the border") {
  check_closest_points(SaddleSurface(2), 11, 10);
  check_closest_points(SaddleSurface(10), 12, 10);
  check_closest_points(ParaboloidSurface(4), 13, 10);
}

TEST_CASE("saddle: closest point of a far point above the ridge") {
  SaddleSurface s(10);
  const Vec3 q(0, 0, 0.5);  // far above the centre: the nearest points are at the +-x corners region
  const SurfacePoint f = s.closest_point(q);
  const Vec2 b = brute_closest(s, q);
  CHECK((f.position - q).norm() <= (s.eval(b).position - q).norm() + 1e-9);
}

TEST_CASE("height fields: normals match finite differences") {
  SaddleSurface s(5);
  ParaboloidSurface w(4);
  Rng rng(3);
  for (const HeightFieldSurface* hf : {static_cast<const HeightFieldSurface*>(&s), static_cast<const HeightFieldSurface*>(&w)})
    for (int i = 0; i < 50; ++i) {
      const Vec2 uv(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1));
      const double e = 1e-6;
      const Vec3 du = (hf->eval(uv + Vec2(e, 0)).position - hf->eval(uv - Vec2(e, 0)).position) / (2 * e);
      const Vec3 dv = (hf->eval(uv + Vec2(0, e)).position - hf->eval(uv - Vec2(0, e)).position) / (2 * e);
      const Vec3 n = du.cross(dv).normalized();
      Vec3 su, sv;
      const SurfacePoint p = hf->eval(uv, &su, &sv);
      CHECK(p.normal.dot(n) > 1 - 1e-9);
      CHECK((su - du).norm() < 1e-6);
      CHECK((sv - dv).norm() < 1e-6);
      CHECK(p.normal.z() > 0);
    }
}

TEST_CASE("height fields: area by quadrature") {
  ParaboloidSurface w(4);
  CHECK(std::abs(w.area() / w.exact_area() - 1) < 1e-10);
  CHECK(std::abs(ParaboloidSurface(0).area() / (kPi * 0.0225) - 1) < 1e-12);
  CHECK(std::abs(SaddleSurface(0).area() - 0.09) < 1e-14);
  // saddle: Richardson-extrapolated midpoint sums (independent of the library's rule)
  for (double k : {2.0, 10.0}) {
    SaddleSurface s(k);
    auto mid = [&](int n) {
      double sum = 0;
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          const double x = -0.15 + 0.3 * (i + 0.5) / n, y = -0.15 + 0.3 * (j + 0.5) / n;
          sum += std::sqrt(1 + 4 * k * k * (x * x + y * y));
        }
      return sum * 0.09 / (double(n) * n);
    };
    const double a1 = mid(500), a2 = mid(1000);
    const double ref = (4 * a2 - a1) / 3;
    CHECK(std::abs(s.area() / ref - 1) < 1e-9);
  }
}

TEST_CASE("saddle: sampling is area-uniform (chi-square over chart cells)") {
  SaddleSurface s(10);
  const size_t N = 20000;
  std::vector<SurfacePoint> pts;
  s.sample(N, 7, pts);
  REQUIRE(pts.size() == N);
  const int B = 8;
  const double a = 0.15, w = 2 * a / B;
  std::vector<double> obs(B * B, 0), expect(B * B), chart_uniform(B * B, double(N) / (B * B));
  for (const auto& p : pts) {
    CHECK(s.chart_contains(p.uv));
    const int i = std::min(B - 1, int((p.uv.x() + a) / w)), j = std::min(B - 1, int((p.uv.y() + a) / w));
    obs[i * B + j] += 1;
  }
  double total = 0;
  for (int i = 0; i < B; ++i)
    for (int j = 0; j < B; ++j) total += expect[i * B + j] = cell_area(s, -a + i * w, -a + (i + 1) * w, -a + j * w, -a + (j + 1) * w);
  CHECK(std::abs(total / s.area() - 1) < 1e-4);
  for (double& e : expect) e *= N / total;
  // 63 degrees of freedom: mean 63, sd 11.2; 120 is beyond 5 sd
  CHECK(chi2(obs, expect) < 120);
  // the test has power: chart-uniform sampling would be rejected by far
  CHECK(chi2(obs, chart_uniform) > 1000);
}

TEST_CASE("wok: sampling is area-uniform (chi-square over rings and sectors)") {
  ParaboloidSurface s(4);
  const size_t N = 20000;
  std::vector<SurfacePoint> pts;
  s.sample(N, 9, pts);
  const int R = 6, S = 8;
  const double a = 0.15;
  std::vector<double> obs(R * S, 0), expect(R * S);
  for (const auto& p : pts) {
    const double rho = p.uv.norm(), th = std::atan2(p.uv.y(), p.uv.x()) + kPi;
    CHECK(rho <= a);
    obs[std::min(R - 1, int(rho / a * R)) * S + std::min(S - 1, int(th / (2 * kPi) * S))] += 1;
  }
  // exact ring areas from the closed form of the paraboloid area up to radius rho
  auto cap = [&](double rho) { return kPi / (6 * 16.0) * (std::pow(1 + 4 * 16.0 * rho * rho, 1.5) - 1); };
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < S; ++j) expect[i * S + j] = (cap(a * (i + 1) / R) - cap(a * i / R)) / S / s.area() * N;
  CHECK(chi2(obs, expect) < 47 + 5 * std::sqrt(2 * 47.0));
}

TEST_CASE("sampling: same seed same points, other seed other points") {
  SaddleSurface s(5);
  std::vector<SurfacePoint> a, b, c;
  s.sample(100, 1, a);
  s.sample(100, 1, b);
  s.sample(100, 2, c);
  for (size_t i = 0; i < a.size(); ++i) CHECK(a[i].position == b[i].position);
  CHECK(a[0].position != c[0].position);
}

TEST_CASE("saddle tessellation: a disk on the surface with border vertices on the border") {
  for (double k : {0.0, 10.0}) {
    SaddleSurface s(k);
    Mesh m;
    const double e = 0.01;
    REQUIRE(s.tessellate(e, m).ok());
    REQUIRE(validate(m).ok());
    const Topology t = topo_of(m);
    CHECK(t.components == 1);
    CHECK(t.boundary_loops == 1);
    CHECK(t.euler_characteristic == 1);
    for (const Vec3& p : m.positions) CHECK(std::abs(p.z() - k * (p.x() * p.x() - p.y() * p.y())) < 1e-15);
    for (Index h : t.boundary_loop_halfedges[0]) {
      const Vec3& p = m.positions[m.face_indices[h]];
      CHECK(std::max(std::abs(p.x()), std::abs(p.y())) == doctest::Approx(0.15).epsilon(1e-15));
    }
    for (Index f = 0; f < m.num_faces(); ++f) CHECK(m.face_area_vector(f).z() > 0);  // upward, like the normal
    // edges: about e in 3-D everywhere (the arc-length grading keeps the steep corners fine)
    double sum = 0, mx = 0;
    for (Index f = 0; f < m.num_faces(); ++f)
      for (Index i = 0; i < 3; ++i) {
        const double l = (m.positions[m.face_vertex(f, i)] - m.positions[m.face_vertex(f, (i + 1) % 3)]).norm();
        sum += l; mx = std::max(mx, l);
      }
    CHECK(sum / (3 * m.num_faces()) == doctest::Approx(e).epsilon(0.25));
    CHECK(mx < 2 * e);
    CHECK(m.area() == doctest::Approx(s.area()).epsilon(0.01));
  }
  Mesh m;
  CHECK(SaddleSurface(2).tessellate(0, m).code == Code::invalid_argument);
  CHECK(SaddleSurface(2).tessellate(std::nan(""), m).code == Code::invalid_argument);
  CHECK(SaddleSurface(2).tessellate(1e-6, m).code == Code::budget_exceeded);
}

TEST_CASE("wok tessellation: a disk with its border on the rim") {
  ParaboloidSurface s(4);
  Mesh m;
  REQUIRE(s.tessellate(0.008, m).ok());
  REQUIRE(validate(m).ok());
  const Topology t = topo_of(m);
  CHECK(t.components == 1);
  CHECK(t.boundary_loops == 1);
  CHECK(t.euler_characteristic == 1);
  for (Index h : t.boundary_loop_halfedges[0]) CHECK(std::hypot(m.positions[m.face_indices[h]].x(), m.positions[m.face_indices[h]].y()) == doctest::Approx(0.15));
  for (Index f = 0; f < m.num_faces(); ++f) CHECK(m.face_area_vector(f).z() > 0);
  CHECK(m.area() == doctest::Approx(s.exact_area()).epsilon(0.01));
}

TEST_CASE("mesh surface: closest point equals brute force over triangles") {
  for (int which = 0; which < 3; ++which) {
    Mesh m = which == 0 ? nuctest::sphere(16, 10, 0.1) : which == 1 ? nuctest::torus(20, 10, 0.1, 0.03)
                        : nuctest::grid(6, 5, 0.2, 0.1, false, [](double x, double y) { return 0.3 * x * y; });
    std::unique_ptr<MeshSurface> s;
    REQUIRE(MeshSurface::create(m, s, "t").ok());
    std::vector<std::array<Index, 3>> tris;
    m.triangulate(tris);
    Rng rng(5 + which);
    for (int i = 0; i < 40; ++i) {
      const Vec3 q(rng.uniform(-0.15, 0.25), rng.uniform(-0.15, 0.15), rng.uniform(-0.15, 0.15));
      double best = 1e300;
      for (const auto& t : tris)
        best = std::min(best, (closest_point_on_triangle(q, m.positions[t[0]], m.positions[t[1]], m.positions[t[2]]) - q).norm());
      const SurfacePoint p = s->closest_point(q);
      CHECK((p.position - q).norm() == doctest::Approx(best).epsilon(1e-12));
      CHECK(std::abs(p.normal.norm() - 1) < 1e-12);
      CHECK(p.face >= 0);
      CHECK(p.face < m.num_faces());
    }
  }
}

TEST_CASE("mesh surface: interpolated normals on a sphere point outward, radially") {
  std::unique_ptr<MeshSurface> s;
  REQUIRE(MeshSurface::create(nuctest::sphere(48, 24, 1.0), s).ok());
  std::vector<SurfacePoint> pts;
  s->sample(500, 3, pts);
  for (const auto& p : pts) CHECK(p.normal.dot(p.position.normalized()) > 0.995);
  // a face's winding decides the side: the flipped mesh gives inward normals
  Mesh flipped = nuctest::sphere(48, 24, 1.0);
  for (Index f = 0; f < flipped.num_faces(); ++f)
    std::reverse(flipped.face_indices.begin() + flipped.face_offsets[f], flipped.face_indices.begin() + flipped.face_offsets[f + 1]);
  REQUIRE(MeshSurface::create(flipped, s).ok());
  CHECK(s->closest_point(Vec3(2, 0.1, 0.3)).normal.x() < -0.99);
}

TEST_CASE("mesh surface: sampling is area-uniform over faces (chi-square), any topology") {
  // a grid with very unequal cells plus a hole, and a torus
  Mesh g = nuctest::grid(8, 8, 1.0, 1.0, false, [](double x, double y) { return 0.5 * x * x * x + 0.2 * y; });
  for (Vec3& p : g.positions) p.x() = p.x() * p.x();  // cells grow along x
  Mesh holed;
  holed.positions = g.positions;
  for (Index f = 0; f < g.num_faces(); ++f)
    if (f != 27 && f != 28) holed.add_face(g.face_begin(f), g.face_size(f));
  for (const Mesh* m : {static_cast<const Mesh*>(&holed), static_cast<const Mesh*>(nullptr)}) {
    const Mesh mm = m ? *m : nuctest::torus(12, 8, 1.0, 0.4);
    std::unique_ptr<MeshSurface> s;
    REQUIRE(MeshSurface::create(mm, s).ok());
    const size_t N = 30000;
    std::vector<SurfacePoint> pts;
    s->sample(N, 21, pts);
    std::vector<double> obs(size_t(mm.num_faces()), 0), expect(size_t(mm.num_faces()));
    for (const auto& p : pts) obs[size_t(p.face)] += 1;
    for (Index f = 0; f < mm.num_faces(); ++f) expect[f] = mm.face_area_vector(f).norm() / s->area() * N;
    const double dof = mm.num_faces() - 1;
    CHECK(chi2(obs, expect) < dof + 5 * std::sqrt(2 * dof));
    CHECK(s->area() == doctest::Approx(mm.area()).epsilon(0.02));  // fan vs Newell on warped quads
  }
}

TEST_CASE("mesh surface: invalid meshes are refused with a named element") {
  std::unique_ptr<MeshSurface> s;
  Mesh empty;
  CHECK(MeshSurface::create(empty, s).code == Code::invalid_mesh);
  Mesh bad = nuctest::flat_grid(2, 2);
  bad.face_indices[4] = 99;
  const Status st = MeshSurface::create(bad, s);
  CHECK(st.code == Code::invalid_mesh);
  CHECK(st.message.find("vertex 99") != std::string::npos);
  Mesh nan = nuctest::flat_grid(2, 2);
  nan.positions[3].x() = std::nan("");
  CHECK(MeshSurface::create(nan, s).message.find("vertex 3") != std::string::npos);
  Mesh flat0;
  flat0.add_vertex(Vec3(0, 0, 0)); flat0.add_vertex(Vec3(1, 0, 0)); flat0.add_vertex(Vec3(2, 0, 0));
  flat0.add_face({0, 1, 2});
  CHECK(MeshSurface::create(flat0, s).code == Code::invalid_mesh);
  CHECK(s == nullptr);
}

TEST_CASE("bunny: the embedded mesh is data/bunny.obj scaled to a 0.30 m diagonal") {
  const Mesh b = bunny_mesh();
  REQUIRE(b.num_vertices() == 1839);
  REQUIRE(b.num_faces() == 3674);
  CHECK(b.bounds().diagonal().norm() == doctest::Approx(0.30).epsilon(1e-12));
  CHECK(b.bounds().center().norm() < 1e-12);
  const Topology t = topo_of(b);
  CHECK(t.components == 1);
  CHECK(t.boundary_loops == 0);
  CHECK(t.genus == 0);
  // outward winding: positive enclosed volume
  double vol = 0;
  for (Index f = 0; f < b.num_faces(); ++f)
    vol += b.positions[b.face_vertex(f, 0)].dot(b.positions[b.face_vertex(f, 1)].cross(b.positions[b.face_vertex(f, 2)])) / 6;
  CHECK(vol > 0);
  // the committed OBJ holds the same numbers (before scaling)
  std::ifstream in(nuctest::source_path("data/bunny.obj"));
  REQUIRE(in.good());
  std::vector<Vec3> v;
  std::vector<std::array<Index, 3>> f;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string tag;
    ls >> tag;
    if (tag == "v") { Vec3 p; ls >> p.x() >> p.y() >> p.z(); v.push_back(p); }
    if (tag == "f") { std::array<Index, 3> t3; ls >> t3[0] >> t3[1] >> t3[2]; f.push_back({t3[0] - 1, t3[1] - 1, t3[2] - 1}); }
  }
  REQUIRE(v.size() == 1839);
  REQUIRE(f.size() == 3674);
  Eigen::AlignedBox3d box; box.setEmpty();
  for (const Vec3& p : v) box.extend(p);
  const double scale = 0.30 / box.diagonal().norm();
  double worst = 0;
  for (size_t i = 0; i < v.size(); ++i) worst = std::max(worst, ((v[i] - box.center()) * scale - b.positions[i]).norm());
  CHECK(worst < 1e-12);
  for (size_t i = 0; i < f.size(); ++i)
    for (int k = 0; k < 3; ++k) CHECK(f[i][k] == b.face_vertex(Index(i), k));
}

TEST_CASE("bunny-front: one manifold disk on the front, looking toward -x") {
  Mesh m;
  REQUIRE(bunny_front_mesh(m).ok());
  REQUIRE(validate(m).ok());
  const Topology t = topo_of(m);
  CHECK(t.components == 1);
  CHECK(t.boundary_loops == 1);
  CHECK(t.euler_characteristic == 1);
  CHECK(m.num_faces() > 200);
  CHECK(m.num_faces() < 1000);
  Vec3 mean = Vec3::Zero();
  for (Index f = 0; f < m.num_faces(); ++f) mean += m.face_area_vector(f);
  CHECK(mean.normalized().x() < -0.8);  // faces the viewer on -x
  CHECK(m.area() > 0.005);
  CHECK(m.area() < 0.02);
  // reproducible
  Mesh again;
  REQUIRE(bunny_front_mesh(again).ok());
  CHECK(again.positions == m.positions);
  CHECK(again.face_indices == m.face_indices);
}

TEST_CASE("built-in surfaces: every name builds; unknown names are refused with the list") {
  for (const std::string& name : builtin_surface_names()) {
    Status st;
    auto s = make_builtin_surface(name, &st);
    REQUIRE_MESSAGE(st.ok(), st.message);
    REQUIRE(s != nullptr);
    CHECK(s->name() == name);
    CHECK(s->area() > 0);
    Mesh m;
    CHECK(s->tessellate(0.01, m).ok());
    CHECK(m.num_faces() > 100);
  }
  Status st;
  CHECK(make_builtin_surface("saddle-flatt", &st) == nullptr);
  CHECK(st.code == Code::invalid_argument);
  CHECK(st.message.find("saddle-flat,") != std::string::npos);
  auto sf = make_builtin_surface("saddle-flat");
  CHECK(sf->has_chart());
  CHECK(sf->area() == doctest::Approx(SaddleSurface(2).area()));
  CHECK(!make_builtin_surface("bunny-front")->has_chart());
}

}  // TEST_SUITE
