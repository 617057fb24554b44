// B-spline surfaces: evaluation, fitting (exact reproduction, curved patches, the
// LSCM path), trimming, point inversion against brute force, sampling, I/O, errors.
#include "testutil.hpp"
#include <cstdio>

namespace {
const double kPi = 3.14159265358979323846;

/// Disk-like triangulated patch over the polar disk rho <= R0: `rings` rings,
/// 6*k vertices on ring k; z = f(x, y). Consistently oriented (normals +z).
template <class F>
nuc::Mesh polar_disk(int rings, double R0, F f) {
  nuc::Mesh m;
  m.add_vertex(nuc::Vec3(0, 0, f(0.0, 0.0)));
  std::vector<int> first{0};
  for (int k = 1; k <= rings; ++k) {
    first.push_back(m.num_vertices());
    for (int i = 0; i < 6 * k; ++i) {
      const double r = R0 * k / rings, th = 2 * kPi * i / (6 * k);
      m.add_vertex(nuc::Vec3(r * std::cos(th), r * std::sin(th), f(r * std::cos(th), r * std::sin(th))));
    }
  }
  for (int k = 1; k <= rings; ++k) {
    const int n_out = 6 * k, n_in = 6 * (k - 1);
    if (k == 1) {
      for (int i = 0; i < 6; ++i) m.add_face({0, first[1] + i, first[1] + (i + 1) % 6});
      continue;
    }
    // walk both rings by angle, emitting triangles
    int i = 0, j = 0;
    while (i < n_out || j < n_in) {
      const double a_out = double(i + 1) / n_out, a_in = double(j + 1) / n_in;
      const int o0 = first[k] + i % n_out, o1 = first[k] + (i + 1) % n_out;
      const int i0 = first[k - 1] + j % n_in, i1 = first[k - 1] + (j + 1) % n_in;
      if (j >= n_in || (i < n_out && a_out <= a_in)) { m.add_face({i0, o0, o1}); ++i; }
      else { m.add_face({i0, o0, i1}); ++j; }
    }
  }
  return m;
}

nuc::Mesh saddle_mesh(int n, double k) {
  return nuctest::grid(n, n, 0.3, 0.3, true, [k](double x, double y) {
    const double X = x - 0.15, Y = y - 0.15;
    return k * (X * X - Y * Y);
  });
}

/// Brute-force closest point on a trimmed surface: dense uv grid plus the loop
/// polygons, then a shrinking pattern search in uv restricted to the domain.
double brute_distance(const nuc::BSplineSurface& s, const nuc::Vec3& q, nuc::Vec3* foot) {
  const nuc::Vec2 lo = s.domain_min(), hi = s.domain_max();
  double best = 1e300;
  nuc::Vec2 buv = lo;
  const int G = 160;
  for (int j = 0; j <= G; ++j)
    for (int i = 0; i <= G; ++i) {
      const nuc::Vec2 uv(lo.x() + (hi.x() - lo.x()) * i / G, lo.y() + (hi.y() - lo.y()) * j / G);
      if (!s.chart_contains(uv)) continue;
      const double d = (s.eval(uv).position - q).norm();
      if (d < best) { best = d; buv = uv; }
    }
  // the trimming loops: dense samples, then a ternary search on the best edge and
  // its neighbours (the distance along one short edge is unimodal)
  double bbest = 1e300;
  nuc::Vec2 bbuv = lo;
  for (const auto& L : s.trim_loops()) {
    const size_t n = L.size();
    size_t be = 0;
    double bl = 1e300;
    for (size_t e = 0; e < n; ++e)
      for (int k = 0; k < 40; ++k) {
        const double d = (s.eval(L[e] + (L[(e + 1) % n] - L[e]) * (k / 40.0)).position - q).norm();
        if (d < bl) { bl = d; be = e; }
      }
    for (size_t e : {(be + n - 1) % n, be, (be + 1) % n}) {
      const nuc::Vec2 a = L[e], b = L[(e + 1) % n];
      double t0 = 0, t1 = 1;
      auto dist = [&](double t) { return (s.eval(a + t * (b - a)).position - q).norm(); };
      for (int it = 0; it < 100; ++it) {
        const double m1 = t0 + (t1 - t0) / 3, m2 = t1 - (t1 - t0) / 3;
        if (dist(m1) < dist(m2)) t1 = m2; else t0 = m1;
      }
      const double d = dist(0.5 * (t0 + t1));
      if (d < bbest) { bbest = d; bbuv = a + 0.5 * (t0 + t1) * (b - a); }
    }
  }
  double step = (hi - lo).maxCoeff() / G;
  while (step > 1e-13 * (hi - lo).maxCoeff()) {
    bool moved = false;
    for (int dir = 0; dir < 8; ++dir) {
      const double a = dir * kPi / 4;
      nuc::Vec2 uv = buv + step * nuc::Vec2(std::cos(a), std::sin(a));
      if (!s.chart_contains(uv)) continue;
      const double d = (s.eval(uv).position - q).norm();
      if (d < best) { best = d; buv = uv; moved = true; }
    }
    if (!moved) step *= 0.5;
  }
  if (bbest < best) { best = bbest; buv = bbuv; }
  if (foot) *foot = s.eval(buv).position;
  return best;
}

/// Chi-square statistic of `samples` binned on a B x B uv grid against the areas
/// of the bins computed by an independent dense midpoint rule.
double chi_square(const nuc::BSplineSurface& s, const std::vector<nuc::SurfacePoint>& samples, int B) {
  const nuc::Vec2 lo = s.domain_min(), hi = s.domain_max();
  std::vector<double> area(B * B, 0), count(B * B, 0);
  const int M = 40;  // midpoint sub-samples per bin and direction
  const double du = (hi.x() - lo.x()) / (B * M), dv = (hi.y() - lo.y()) / (B * M);
  for (int j = 0; j < B * M; ++j)
    for (int i = 0; i < B * M; ++i) {
      const nuc::Vec2 uv(lo.x() + (i + 0.5) * du, lo.y() + (j + 0.5) * dv);
      if (!s.chart_contains(uv)) continue;
      nuc::Vec3 su, sv;
      s.eval(uv, &su, &sv);
      area[(j / M) * B + i / M] += su.cross(sv).norm() * du * dv;
    }
  double total = 0;
  for (double a : area) total += a;
  for (const auto& p : samples) {
    const int i = std::min(B - 1, int((p.uv.x() - lo.x()) / (hi.x() - lo.x()) * B));
    const int j = std::min(B - 1, int((p.uv.y() - lo.y()) / (hi.y() - lo.y()) * B));
    count[j * B + i] += 1;
  }
  double chi = 0;
  for (int b = 0; b < B * B; ++b) {
    const double e = samples.size() * area[b] / total;
    if (e < 5) continue;  // partial bins at the trim boundary: too few expected
    chi += (count[b] - e) * (count[b] - e) / e;
  }
  return chi;
}

/// A bicubic B-spline height field over [0, 0.3] x [0, 0.2] with 7 x 6 controls,
/// z symmetric in both directions (its best-fit plane is exactly z = const).
nuc::BSplineSurface symmetric_bspline() {
  const int p = 3, nu = 7, nv = 6;
  auto knots = [&](int n, double w) {
    std::vector<double> k;
    for (int i = 0; i <= p; ++i) k.push_back(0);
    for (int i = 1; i < n - p; ++i) k.push_back(w * i / (n - p));
    for (int i = 0; i <= p; ++i) k.push_back(w);
    return k;
  };
  std::vector<double> ku = knots(nu, 0.3), kv = knots(nv, 0.2);
  std::vector<nuc::Vec3> c;
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      // Greville abscissae give x(u) = u, y(v) = v (linear precision)
      double gx = 0, gy = 0;
      for (int r = 1; r <= p; ++r) { gx += ku[i + r]; gy += kv[j + r]; }
      const int si = std::min(i, nu - 1 - i), sj = std::min(j, nv - 1 - j);
      const double z = 0.02 * std::cos(1.3 * si) * (1 + 0.5 * sj) - 0.01 * si * sj;
      c.push_back(nuc::Vec3(gx / p, gy / p, z));
    }
  nuc::BSplineSurface s;
  const nuc::Status st = nuc::BSplineSurface::create(p, p, ku, kv, c, {}, s);
  REQUIRE_MESSAGE(st.ok(), st.message);
  return s;
}
}  // namespace

TEST_SUITE("bspline") {

TEST_CASE("bspline: derivatives match finite differences; partition of unity") {
  const nuc::BSplineSurface s = symmetric_bspline();
  nuc::Rng rng(3);
  for (int t = 0; t < 50; ++t) {
    const nuc::Vec2 uv(rng.uniform(0.01, 0.29), rng.uniform(0.01, 0.19));
    nuc::BSplineDerivatives d;
    s.derivatives(uv, d);
    const double h = 1e-6;
    nuc::BSplineDerivatives a, b, c, e;
    s.derivatives(uv + nuc::Vec2(h, 0), a); s.derivatives(uv - nuc::Vec2(h, 0), b);
    s.derivatives(uv + nuc::Vec2(0, h), c); s.derivatives(uv - nuc::Vec2(0, h), e);
    CHECK((d.su - (a.s - b.s) / (2 * h)).norm() < 1e-7);
    CHECK((d.sv - (c.s - e.s) / (2 * h)).norm() < 1e-7);
    CHECK((d.suu - (a.su - b.su) / (2 * h)).norm() < 1e-5);
    CHECK((d.suv - (c.su - e.su) / (2 * h)).norm() < 1e-5);
    CHECK((d.svv - (c.sv - e.sv) / (2 * h)).norm() < 1e-5);
    // linear precision of the Greville construction: x(u) = u, y(v) = v
    CHECK(std::abs(d.s.x() - uv.x()) < 1e-14);
    CHECK(std::abs(d.s.y() - uv.y()) < 1e-14);
  }
}

TEST_CASE("bspline: knot insertion leaves the surface unchanged") {
  const nuc::BSplineSurface s = symmetric_bspline();
  nuc::BSplineSurface r;
  REQUIRE(s.insert_knots({0.05, 0.05, 0.123}, {0.07}, r).ok());
  CHECK(r.num_control_u() == s.num_control_u() + 3);
  CHECK(r.num_control_v() == s.num_control_v() + 1);
  nuc::Rng rng(5);
  for (int t = 0; t < 200; ++t) {
    const nuc::Vec2 uv(rng.uniform(0, 0.3), rng.uniform(0, 0.2));
    CHECK((r.eval(uv).position - s.eval(uv).position).norm() < 1e-15);
  }
  nuc::BSplineSurface bad;
  CHECK(s.insert_knots({0.4}, {}, bad).code == nuc::Code::invalid_argument);
  CHECK(r.insert_knots({0.05, 0.05}, {}, bad).code == nuc::Code::invalid_argument);  // multiplicity 4 > 3
}

TEST_CASE("bspline: exact reproduction of a B-spline surface") {
  const nuc::BSplineSurface ref = symmetric_bspline();
  // data: a 61 x 41 grid of points on the reference, as a mesh
  nuc::Mesh m = nuctest::grid(60, 40, 0.3, 0.2, true, [&](double x, double y) { return ref.eval(nuc::Vec2(x, y)).position.z(); });
  nuc::FitParams fp;
  fp.control_u = 7; fp.control_v = 6; fp.smoothness = 0;
  nuc::BSplineSurface fit; nuc::FitReport rep;
  const nuc::Status st = nuc::fit_bspline(m, fp, fit, &rep);
  REQUIRE_MESSAGE(st.ok(), st.message);
  CHECK(rep.parameterisation == nuc::Parameterisation::planar);
  CHECK(rep.max_distance < 1e-12);
  // independent check on points the fit never saw
  nuc::Rng rng(9);
  double worst = 0;
  for (int t = 0; t < 500; ++t) {
    const nuc::Vec3 p = ref.eval(nuc::Vec2(rng.uniform(0, 0.3), rng.uniform(0, 0.2))).position;
    worst = std::max(worst, (fit.closest_point(p).position - p).norm());
  }
  CHECK(worst < 1e-12);
}

TEST_CASE("bspline: exact reproduction of the quadratic saddles") {
  for (double k : {1.0, 3.0, 5.0}) {
    CAPTURE(k);
    const nuc::Mesh m = saddle_mesh(24, k);
    nuc::FitParams fp;
    fp.smoothness = 0;
    nuc::BSplineSurface fit; nuc::FitReport rep;
    const nuc::Status st = nuc::fit_bspline(m, fp, fit, &rep);
    REQUIRE_MESSAGE(st.ok(), st.message);
    CHECK(rep.parameterisation == nuc::Parameterisation::planar);
    CHECK(rep.max_distance < 1e-12);
    // the fitted surface is the saddle everywhere in the domain, not just at the data
    nuc::Rng rng(11);
    std::vector<nuc::SurfacePoint> pts;
    fit.sample(2000, 1, pts);
    REQUIRE(pts.size() == 2000);
    double worst = 0;
    for (const auto& p : pts) {
      const double X = p.position.x() - 0.15, Y = p.position.y() - 0.15;
      worst = std::max(worst, std::abs(p.position.z() - k * (X * X - Y * Y)));
      // normal of z = k(x^2 - y^2): (-2kX, 2kY, 1) / |.|, up to orientation (+z here)
      const nuc::Vec3 n = nuc::Vec3(-2 * k * X, 2 * k * Y, 1).normalized();
      CHECK(p.normal.dot(n) > 1 - 1e-12);
    }
    CHECK(worst < 1e-12);
    // area against an independent midpoint rule over the square
    double A = 0;
    const int G = 600;
    for (int j = 0; j < G; ++j)
      for (int i = 0; i < G; ++i) {
        const double X = -0.15 + 0.3 * (i + 0.5) / G, Y = -0.15 + 0.3 * (j + 0.5) / G;
        A += std::sqrt(1 + 4 * k * k * (X * X + Y * Y)) * (0.3 / G) * (0.3 / G);
      }
    CHECK(fit.area() == doctest::Approx(A).epsilon(1e-5));
  }
}

TEST_CASE("bspline: sphere cap (height field) fitted within tolerance; curvature") {
  const double R = 0.2, rho = 0.12;
  const nuc::Mesh m = polar_disk(16, rho, [&](double x, double y) { return std::sqrt(R * R - x * x - y * y); });
  nuc::FitParams fp;
  fp.tolerance = 2e-5;
  nuc::BSplineSurface fit; nuc::FitReport rep;
  const nuc::Status st = nuc::fit_bspline(m, fp, fit, &rep);
  REQUIRE_MESSAGE(st.ok(), st.message);
  CHECK(rep.parameterisation == nuc::Parameterisation::planar);
  CHECK(rep.met_tolerance);
  CHECK(rep.max_distance <= 2e-5);
  CHECK(rep.rms_distance <= rep.max_distance);
  // samples of the fit lie on the sphere (the mesh interpolates it; chords sag by
  // (edge^2 / 8R) ~ 3e-5 between vertices, so allow the tolerance plus that)
  std::vector<nuc::SurfacePoint> pts;
  fit.sample(3000, 7, pts);
  REQUIRE(pts.size() == 3000);
  for (const auto& p : pts) {
    CHECK(std::abs(p.position.norm() - R) < 2e-5 + 4e-5);
    CHECK(p.normal.dot(p.position.normalized()) > 0.999);
    CHECK(std::hypot(p.position.x(), p.position.y()) < rho * 1.0001);
  }
  // curvature near the centre: both principal curvatures about 1/R, bending towards
  // the centre, i.e. away from the outward normal -> negative
  const nuc::InversionResult c = fit.invert(nuc::Vec3(0.01, -0.02, 0.3));
  const nuc::Curvature k = fit.curvature(c.point.uv);
  CHECK(k.k1 == doctest::Approx(-1 / R).epsilon(0.02));
  CHECK(k.k2 == doctest::Approx(-1 / R).epsilon(0.02));
  // area against the cap area 2 pi R h (the mesh's polygonal rim loses a little)
  const double h = R - std::sqrt(R * R - rho * rho);
  CHECK(fit.area() == doctest::Approx(2 * kPi * R * h).epsilon(5e-3));
}

TEST_CASE("bspline: 3/4 cylinder is not a height field -> LSCM path") {
  const double R = 0.08, H = 0.2;
  const int nt = 48, nz = 16;
  nuc::Mesh m;
  for (int j = 0; j <= nz; ++j)
    for (int i = 0; i <= nt; ++i) {
      const double th = 1.5 * kPi * i / nt;
      m.add_vertex(nuc::Vec3(R * std::cos(th), R * std::sin(th), H * j / nz));
    }
  auto id = [&](int i, int j) { return nuc::Index(j * (nt + 1) + i); };
  for (int j = 0; j < nz; ++j)
    for (int i = 0; i < nt; ++i) {
      m.add_face({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.add_face({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  nuc::FitParams fp;
  fp.tolerance = 5e-5;
  nuc::BSplineSurface fit; nuc::FitReport rep;
  nuc::Status st = nuc::fit_bspline(m, fp, fit, &rep);
  REQUIRE_MESSAGE(st.ok(), st.message);
  CHECK(rep.parameterisation == nuc::Parameterisation::lscm);
  CHECK(rep.met_tolerance);
  std::vector<nuc::SurfacePoint> pts;
  fit.sample(2000, 3, pts);
  REQUIRE(pts.size() == 2000);
  for (const auto& p : pts) {
    const double r = std::hypot(p.position.x(), p.position.y());
    CHECK(std::abs(r - R) < 5e-5 + 2e-5);  // + chord sag of the input mesh
  }
  CHECK(fit.area() == doctest::Approx(1.5 * kPi * R * H).epsilon(2e-3));
  // asking for a planar projection explicitly is refused with a reason
  fp.parameterisation = nuc::Parameterisation::planar;
  st = nuc::fit_bspline(m, fp, fit, &rep);
  CHECK(st.code == nuc::Code::unsupported);
  CHECK(st.message.find("height field") != std::string::npos);
  // the harmonic fallback also works on it
  fp.parameterisation = nuc::Parameterisation::harmonic;
  fp.tolerance = 2e-4;
  st = nuc::fit_bspline(m, fp, fit, &rep);
  REQUIRE_MESSAGE(st.ok(), st.message);
  CHECK(rep.parameterisation == nuc::Parameterisation::harmonic);
  CHECK(rep.max_distance < 1e-3);
}

TEST_CASE("bspline: point inversion matches brute force, also near the trim boundary") {
  // a bumpy disk-like patch with a hole: trimming by an outer and an inner loop
  auto f = [](double x, double y) { return 0.03 * std::sin(18 * x) * std::cos(14 * y) + 0.8 * x * y; };
  nuc::Mesh disk = polar_disk(14, 0.14, f);
  // punch a hole: drop faces whose centroid is within 0.04 of (0.05, 0)
  nuc::Mesh holed;
  holed.positions = disk.positions;
  for (nuc::Index fi = 0; fi < disk.num_faces(); ++fi) {
    const nuc::Vec3 c = (disk.positions[disk.face_vertex(fi, 0)] + disk.positions[disk.face_vertex(fi, 1)] +
                         disk.positions[disk.face_vertex(fi, 2)]) / 3;
    if (std::hypot(c.x() - 0.05, c.y()) < 0.03) continue;
    holed.add_face(disk.face_begin(fi), 3);
  }
  nuc::RepairParams rp;  // drop the vertices the hole left unreferenced
  nuc::Mesh patch;
  REQUIRE(nuc::repair(holed, patch, rp).ok());
  nuc::FitParams fp;
  fp.tolerance = 1e-4;
  nuc::BSplineSurface fit; nuc::FitReport rep;
  const nuc::Status st = nuc::fit_bspline(patch, fp, fit, &rep);
  REQUIRE_MESSAGE(st.ok(), st.message);
  CHECK(fit.trim_loops().size() == 2);
  CHECK(rep.met_tolerance);
  // the hole is outside the domain, the ring around it inside
  CHECK(fit.invert(nuc::Vec3(0.05, 0, f(0.05, 0))).on_boundary);
  CHECK_FALSE(fit.invert(nuc::Vec3(-0.05, 0, f(-0.05, 0))).on_boundary);
  nuc::Rng rng(21);
  int near_boundary = 0;
  for (int t = 0; t < 60; ++t) {
    nuc::Vec3 q;
    if (t % 3 == 0) {
      // beyond the outer rim or over the hole: the foot point is on a trimming loop
      const double a = rng.uniform(0, 2 * kPi), r = t % 2 ? rng.uniform(0.15, 0.2) : 0.0;
      q = t % 2 ? nuc::Vec3(r * std::cos(a), r * std::sin(a), rng.uniform(-0.05, 0.05))
                : nuc::Vec3(0.05 + 0.01 * std::cos(a), 0.01 * std::sin(a), rng.uniform(-0.05, 0.05));
    } else {
      const double a = rng.uniform(0, 2 * kPi), r = rng.uniform(0, 0.135);
      q = nuc::Vec3(r * std::cos(a), r * std::sin(a), f(r * std::cos(a), r * std::sin(a)) + rng.uniform(-0.01, 0.01));
    }
    const nuc::InversionResult inv = fit.invert(q);
    nuc::Vec3 foot;
    const double bd = brute_distance(fit, q, &foot);
    CAPTURE(t);
    CAPTURE(q.transpose());
    CHECK(inv.distance <= bd + 1e-9);
    CHECK(inv.distance >= bd - 1e-9);
    CHECK((inv.point.position - foot).norm() < 1e-5);
    CHECK(std::abs((inv.point.position - q).norm() - inv.distance) < 1e-15);
    CHECK((fit.chart_contains(inv.point.uv) || inv.on_boundary));
    near_boundary += inv.on_boundary;
  }
  CHECK(near_boundary >= 15);
}

TEST_CASE("bspline: point inversion on the saddle and the sphere cap") {
  for (int shape = 0; shape < 2; ++shape) {
    const double R = 0.2;
    const nuc::Mesh m = shape == 0 ? saddle_mesh(20, 5.0)
                                   : polar_disk(12, 0.12, [&](double x, double y) { return std::sqrt(R * R - x * x - y * y); });
    nuc::FitParams fp;
    nuc::BSplineSurface fit;
    REQUIRE(nuc::fit_bspline(m, fp, fit).ok());
    nuc::Rng rng(31 + shape);
    for (int t = 0; t < 25; ++t) {
      const nuc::Vec3 q(rng.uniform(-0.2, 0.35), rng.uniform(-0.2, 0.35), rng.uniform(-0.1, 0.3));
      const nuc::InversionResult inv = fit.invert(q);
      const double bd = brute_distance(fit, q, nullptr);
      CAPTURE(shape); CAPTURE(q.transpose());
      CHECK(inv.distance == doctest::Approx(bd).epsilon(1e-9));
      CHECK(inv.distance <= bd + 1e-10);
    }
  }
}

TEST_CASE("bspline: sampling is area-uniform (chi-square) and deterministic") {
  const nuc::BSplineSurface s = symmetric_bspline();
  std::vector<nuc::SurfacePoint> a, b, c;
  s.sample(40000, 77, a);
  s.sample(40000, 77, b);
  s.sample(40000, 78, c);
  REQUIRE(a.size() == 40000);
  bool same = true, differ = false;
  for (size_t i = 0; i < a.size(); ++i) {
    same = same && (a[i].position == b[i].position) && (a[i].uv == b[i].uv);
    differ = differ || (a[i].position != c[i].position);
  }
  CHECK(same);
  CHECK(differ);
  // 10 x 10 bins, 99 degrees of freedom: the 0.1 % critical value is 148.2
  const double chi = chi_square(s, a, 10);
  CHECK(chi < 148.2);
  // a strongly non-uniform area element: sampling uniformly in uv would fail this
  nuc::BSplineSurface sad;
  REQUIRE(nuc::fit_bspline(saddle_mesh(20, 12.0), nuc::FitParams{}, sad).ok());
  sad.sample(40000, 5, a);
  CHECK(chi_square(sad, a, 10) < 148.2);
  // trimmed domain (disk): samples stay inside, bins cut by the rim are skipped
  nuc::BSplineSurface cap;
  REQUIRE(nuc::fit_bspline(polar_disk(10, 0.12, [](double x, double y) { return 3 * x * x + y * y; }), nuc::FitParams{}, cap).ok());
  cap.sample(40000, 9, a);
  for (const auto& p : a) CHECK(cap.chart_contains(p.uv));
  CHECK(chi_square(cap, a, 10) < 148.2);
}

TEST_CASE("bspline: tessellation of a trimmed patch is a valid disk following the trim") {
  nuc::BSplineSurface cap;
  const double rho = 0.12;
  REQUIRE(nuc::fit_bspline(polar_disk(10, rho, [](double x, double y) { return 2 * x * x - y * y; }), nuc::FitParams{}, cap).ok());
  nuc::Mesh t;
  REQUIRE(cap.tessellate(0.01, t).ok());
  CHECK(nuc::validate(t).ok());
  nuc::Adjacency adj;
  REQUIRE(nuc::build_adjacency(t, adj).ok());
  const nuc::Topology topo = nuc::compute_topology(t, adj);
  CHECK(topo.components == 1);
  CHECK(topo.boundary_loops == 1);
  CHECK(topo.genus == 0);
  CHECK(t.area() == doctest::Approx(cap.area()).epsilon(3e-3));
  // boundary vertices lie on the rim (the fitted trim follows the patch boundary,
  // a polygon inscribed in the circle)
  for (nuc::Index h = 0; h < t.num_halfedges(); ++h) {
    if (!adj.is_boundary(h)) continue;
    const nuc::Vec3 p = t.positions[adj.source(t, h)];
    CHECK(std::hypot(p.x(), p.y()) == doctest::Approx(rho).epsilon(0.01));
  }
  // edge lengths near the requested 0.01
  double sum = 0; int n = 0;
  for (nuc::Index f = 0; f < t.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) { sum += (t.positions[t.face_vertex(f, k)] - t.positions[t.face_vertex(f, (k + 1) % 3)]).norm(); ++n; }
  CHECK(sum / n > 0.006);
  CHECK(sum / n < 0.013);
  nuc::Mesh bad;
  CHECK(cap.tessellate(0, bad).code == nuc::Code::invalid_argument);
  CHECK(cap.tessellate(1e-9, bad).code == nuc::Code::budget_exceeded);
}

TEST_CASE("bspline: bumpy disk-like patch (stand-in for the bunny patch) within tolerance") {
  // NOTE: the built-in bunny-front patch of 50_surface.hpp was not available when this
  // was written; this generated patch has the same size (0.30 m bbox diagonal scale).
  auto f = [](double x, double y) { return 0.02 * std::sin(25 * x + 3) * std::sin(21 * y) + 0.6 * x * x; };
  const nuc::Mesh m = polar_disk(20, 0.1, f);
  nuc::FitParams fp;  // default tolerance: 1e-3 of the bbox diagonal
  nuc::BSplineSurface fit; nuc::FitReport rep;
  REQUIRE(nuc::fit_bspline(m, fp, fit, &rep).ok());
  const double diag = m.bounds().diagonal().norm();
  CHECK(rep.tolerance == doctest::Approx(1e-3 * diag));
  CHECK(rep.met_tolerance);
  CHECK(rep.max_distance <= 1e-3 * diag);
  // the trimming curve follows the patch boundary: every rim vertex of the input
  // is within the tolerance of the fitted surface's trim curve image
  const auto& loop = fit.trim_loops().at(0);
  for (int i = 0; i < 120; ++i) {
    const double a = 2 * kPi * i / 120;
    const nuc::Vec3 rim(0.1 * std::cos(a), 0.1 * std::sin(a), f(0.1 * std::cos(a), 0.1 * std::sin(a)));
    const nuc::InversionResult inv = fit.invert(rim + nuc::Vec3(0.01 * std::cos(a), 0.01 * std::sin(a), 0));
    CHECK(inv.on_boundary);
    CHECK((inv.point.position - rim).norm() < 0.012);
  }
  CHECK(loop.size() == 120);
}

TEST_CASE("bspline: the frontal bunny patch: tolerance, trim follows the boundary, inversion") {
  nuc::Mesh patch;
  REQUIRE(nuc::bunny_front_mesh(patch).ok());
  const double diag = patch.bounds().diagonal().norm();
  nuc::FitParams fp;
  fp.tolerance = 5e-3 * diag;  // stated tolerance: 0.5 % of the patch size (the patch has only ~220 vertices)
  nuc::BSplineSurface fit; nuc::FitReport rep;
  const nuc::Status st = nuc::fit_bspline(patch, fp, fit, &rep);
  REQUIRE_MESSAGE(st.ok(), st.message);
  MESSAGE("bunny-front: " << rep.num_points << " points, " << std::string(nuc::parameterisation_name(rep.parameterisation)) << ", "
          << rep.control_u << "x" << rep.control_v << " controls, rms " << rep.rms_distance << ", max " << rep.max_distance);
  CHECK(rep.met_tolerance);
  CHECK(rep.max_distance <= 5e-3 * diag);
  // every input vertex is within the tolerance of the fitted surface (true closest point)
  double worst = 0;
  for (const nuc::Vec3& p : patch.positions) worst = std::max(worst, fit.invert(p).distance);
  CHECK(worst <= 5e-3 * diag);
  // the trimming curve follows the patch boundary: boundary vertices invert onto it
  nuc::Adjacency adj;
  REQUIRE(nuc::build_adjacency(patch, adj).ok());
  int nb = 0, on = 0;
  for (nuc::Index h = 0; h < patch.num_halfedges(); ++h) {
    if (!adj.is_boundary(h)) continue;
    const nuc::Vec3 p = patch.positions[adj.source(patch, h)];
    const nuc::InversionResult r = fit.invert(p);
    ++nb;
    on += r.distance <= 5e-3 * diag;
  }
  CHECK(nb > 20);
  CHECK(on == nb);
  // inversion against brute force, points near the surface and beyond the rim
  nuc::Rng rng(8);
  std::vector<nuc::SurfacePoint> smp;
  fit.sample(12, 3, smp);
  for (size_t i = 0; i < smp.size(); ++i) {
    const nuc::Vec3 q = smp[i].position + smp[i].normal * rng.uniform(-0.02, 0.02) +
                        nuc::Vec3(rng.uniform(-0.03, 0.03), rng.uniform(-0.03, 0.03), rng.uniform(-0.03, 0.03));
    const double bd = brute_distance(fit, q, nullptr);
    const nuc::InversionResult r = fit.invert(q);
    CAPTURE(q.transpose());
    CHECK(r.distance <= bd + 1e-9);
    CHECK(r.distance >= bd - 1e-6);
  }
}

TEST_CASE("bspline: text format round-trips bit-exactly") {
  nuc::BSplineSurface cap;
  REQUIRE(nuc::fit_bspline(polar_disk(8, 0.1, [](double x, double y) { return x * y + 0.1 * x; }), nuc::FitParams{}, cap).ok());
  const std::string text = nuc::format_bspline(cap);
  nuc::BSplineSurface back;
  REQUIRE(nuc::parse_bspline(text, back).ok());
  CHECK(nuc::format_bspline(back) == text);
  CHECK(back.control() == cap.control());
  CHECK(back.knots_u() == cap.knots_u());
  CHECK(back.trim_loops() == cap.trim_loops());
  const std::string path = "/tmp/nuc_test_bspline_roundtrip.txt";
  REQUIRE(nuc::write_bspline(path, cap).ok());
  REQUIRE(nuc::read_bspline(path, back).ok());
  CHECK(back.control() == cap.control());
  std::remove(path.c_str());
  // malformed input names the line
  nuc::Status st = nuc::parse_bspline("nuc-bspline 1\ndegree 3 3\nknots_u 8\n0 0 0 0 1 1 1 x\n", back);
  CHECK(st.code == nuc::Code::parse_error);
  CHECK(st.message.find("line 4") != std::string::npos);
  CHECK(nuc::parse_bspline("hello", back).code == nuc::Code::parse_error);
  CHECK(nuc::read_bspline("/nonexistent/dir/x.bsp", back).code == nuc::Code::io_error);
}

TEST_CASE("bspline: point-cloud fit (height field, convex-hull trim)") {
  std::vector<nuc::Vec3> pts;
  nuc::Rng rng(4);
  for (int i = 0; i < 3000; ++i) {
    const double x = rng.uniform(-0.1, 0.1), y = rng.uniform(-0.1, 0.1);
    pts.push_back(nuc::Vec3(x, y, 1.5 * x * x - 0.5 * y * y + 0.2 * x * y));
  }
  // the best-fit plane is tilted, so z over it is not a polynomial: tolerance-driven
  nuc::FitParams fp;
  fp.tolerance = 1e-8;
  nuc::BSplineSurface fit; nuc::FitReport rep;
  REQUIRE(nuc::fit_bspline(pts, fp, fit, &rep).ok());
  CHECK(rep.met_tolerance);
  CHECK(rep.max_distance <= 1e-8);
  CHECK(rep.parameterisation == nuc::Parameterisation::planar);
  for (int i = 0; i < 100; ++i) CHECK(fit.chart_contains(fit.invert(pts[i]).point.uv));
}

TEST_CASE("bspline: bad inputs give clear errors") {
  nuc::BSplineSurface s;
  nuc::FitParams fp;
  // fewer points than control points
  nuc::Status st = nuc::fit_bspline(nuctest::flat_grid(2, 2), fp, s);
  CHECK(st.code == nuc::Code::invalid_argument);
  CHECK(st.message.find("fewer") != std::string::npos);
  std::vector<nuc::Vec3> few(10, nuc::Vec3::Zero());
  CHECK(nuc::fit_bspline(few, fp, s).code == nuc::Code::invalid_argument);
  nuc::FitParams grid_fp; grid_fp.control_u = 20; grid_fp.control_v = 20;
  st = nuc::fit_bspline(nuctest::flat_grid(10, 10), grid_fp, s);
  CHECK(st.code == nuc::Code::invalid_argument);
  CHECK(st.message.find("fewer") != std::string::npos);
  // coincident and collinear points
  std::vector<nuc::Vec3> same(100, nuc::Vec3(1, 2, 3));
  st = nuc::fit_bspline(same, fp, s);
  CHECK(st.code == nuc::Code::invalid_argument);
  CHECK(st.message.find("coincide") != std::string::npos);
  std::vector<nuc::Vec3> line;
  for (int i = 0; i < 100; ++i) line.push_back(nuc::Vec3(i, 2 * i, -i));
  st = nuc::fit_bspline(line, fp, s);
  CHECK(st.code == nuc::Code::invalid_argument);
  CHECK(st.message.find("collinear") != std::string::npos);
  // NaN
  std::vector<nuc::Vec3> nan_pts(100, nuc::Vec3(0, 0, 0));
  for (int i = 0; i < 100; ++i) nan_pts[i] = nuc::Vec3(i % 10, i / 10, 0);
  nan_pts[42].y() = std::numeric_limits<double>::quiet_NaN();
  st = nuc::fit_bspline(nan_pts, fp, s);
  CHECK(st.code == nuc::Code::invalid_argument);
  CHECK(st.message.find("point 42") != std::string::npos);
  nuc::Mesh nan_mesh = nuctest::flat_grid(5, 5);
  nan_mesh.positions[7].z() = std::numeric_limits<double>::quiet_NaN();
  st = nuc::fit_bspline(nan_mesh, fp, s);
  CHECK(st.code == nuc::Code::invalid_mesh);
  CHECK(st.message.find("vertex 7") != std::string::npos);
  // closed, genus > 0, several components: use the mesh surface mode
  st = nuc::fit_bspline(nuctest::sphere(12, 8), fp, s);
  CHECK(st.code == nuc::Code::unsupported);
  CHECK(st.message.find("closed") != std::string::npos);
  CHECK(st.message.find("mesh surface mode") != std::string::npos);
  st = nuc::fit_bspline(nuctest::torus(12, 8), fp, s);
  CHECK(st.code == nuc::Code::unsupported);
  CHECK(st.message.find("mesh surface mode") != std::string::npos);
  st = nuc::fit_bspline(nuctest::disjoint_union(nuctest::flat_grid(5, 5), nuctest::flat_grid(5, 5), nuc::Vec3(3, 0, 0)), fp, s);
  CHECK(st.code == nuc::Code::unsupported);
  CHECK(st.message.find("components") != std::string::npos);
  // non-manifold: three triangles on one edge
  nuc::Mesh nm = nuctest::flat_grid(4, 4);
  const nuc::Index extra = nm.add_vertex(nuc::Vec3(0.1, 0.1, 1));
  nm.add_face({0, 1, extra});
  st = nuc::fit_bspline(nm, fp, s);
  CHECK(st.code == nuc::Code::invalid_mesh);
  // empty mesh, bad parameters
  CHECK(nuc::fit_bspline(nuc::Mesh{}, fp, s).code == nuc::Code::invalid_mesh);
  nuc::FitParams bad = fp; bad.degree = 0;
  CHECK(nuc::fit_bspline(nuctest::flat_grid(5, 5), bad, s).code == nuc::Code::invalid_argument);
  bad = fp; bad.smoothness = std::numeric_limits<double>::quiet_NaN();
  CHECK(nuc::fit_bspline(nuctest::flat_grid(5, 5), bad, s).code == nuc::Code::invalid_argument);
  bad = fp; bad.control_u = 3; bad.control_v = 3;
  CHECK(nuc::fit_bspline(nuctest::flat_grid(5, 5), bad, s).code == nuc::Code::invalid_argument);
  bad = fp; bad.parameterisation = nuc::Parameterisation::lscm;
  CHECK(nuc::fit_bspline(nan_pts, bad, s).code == nuc::Code::invalid_argument);
  // create(): clamping, sizes, NaN
  std::vector<double> k{0, 0, 0, 0, 1, 1, 1, 1};
  std::vector<nuc::Vec3> c(16, nuc::Vec3::Zero());
  CHECK(nuc::BSplineSurface::create(3, 3, k, k, c, {}, s).ok());
  CHECK(nuc::BSplineSurface::create(3, 3, {0, 0, 0, 0.5, 1, 1, 1, 1}, k, c, {}, s).code == nuc::Code::invalid_argument);
  CHECK(nuc::BSplineSurface::create(3, 3, k, k, std::vector<nuc::Vec3>(15), {}, s).code == nuc::Code::invalid_argument);
  c[3].x() = std::numeric_limits<double>::infinity();
  CHECK(nuc::BSplineSurface::create(3, 3, k, k, c, {}, s).code == nuc::Code::invalid_argument);
  c[3].x() = 0;
  CHECK(nuc::BSplineSurface::create(3, 3, k, k, c, {{nuc::Vec2(0, 0), nuc::Vec2(1, 0)}}, s).code == nuc::Code::invalid_argument);
}

TEST_CASE("bspline: trimming inside test, even-odd with a hole; the Surface interface") {
  std::vector<double> k{0, 0, 1, 1};
  std::vector<nuc::Vec3> c{nuc::Vec3(0, 0, 0), nuc::Vec3(1, 0, 0), nuc::Vec3(0, 1, 0), nuc::Vec3(1, 1, 0)};
  std::vector<std::vector<nuc::Vec2>> loops{
      {nuc::Vec2(0.1, 0.1), nuc::Vec2(0.9, 0.1), nuc::Vec2(0.9, 0.9), nuc::Vec2(0.1, 0.9)},
      {nuc::Vec2(0.4, 0.4), nuc::Vec2(0.4, 0.6), nuc::Vec2(0.6, 0.6), nuc::Vec2(0.6, 0.4)}};
  nuc::BSplineSurface s;
  REQUIRE(nuc::BSplineSurface::create(1, 1, k, k, c, loops, s).ok());
  const nuc::Surface& surf = s;
  CHECK(surf.has_chart());
  CHECK(surf.chart_contains(nuc::Vec2(0.2, 0.2)));
  CHECK_FALSE(surf.chart_contains(nuc::Vec2(0.5, 0.5)));
  CHECK_FALSE(surf.chart_contains(nuc::Vec2(0.05, 0.5)));
  CHECK_FALSE(surf.chart_contains(nuc::Vec2(1.5, 0.5)));
  CHECK(surf.area() == doctest::Approx(0.64 - 0.04).epsilon(1e-9));
  // closest point above the hole lands on the hole's rim, above the outside on the outer rim
  const nuc::SurfacePoint a = surf.closest_point(nuc::Vec3(0.5, 0.45, 1));
  CHECK((a.position - nuc::Vec3(0.5, 0.4, 0)).norm() < 1e-12);
  const nuc::SurfacePoint b = surf.closest_point(nuc::Vec3(1.3, 0.5, -0.2));
  CHECK((b.position - nuc::Vec3(0.9, 0.5, 0)).norm() < 1e-12);
  const nuc::SurfacePoint cc = surf.closest_point(nuc::Vec3(-1, -1, 0.3));
  CHECK((cc.position - nuc::Vec3(0.1, 0.1, 0)).norm() < 1e-12);
  const nuc::SurfacePoint d = surf.closest_point(nuc::Vec3(0.3, 0.7, 0.5));
  CHECK((d.position - nuc::Vec3(0.3, 0.7, 0)).norm() < 1e-12);
  CHECK(d.normal.z() == doctest::Approx(1));
  const Eigen::AlignedBox3d box = surf.bounds();
  CHECK(box.min().x() == doctest::Approx(0.1));
  CHECK(box.max().y() == doctest::Approx(0.9));
  nuc::Mesh t;
  REQUIRE(surf.tessellate(0.05, t).ok());
  CHECK(nuc::validate(t).ok());
  CHECK(t.area() == doctest::Approx(0.60).epsilon(1e-9));
  nuc::Adjacency adj;
  REQUIRE(nuc::build_adjacency(t, adj).ok());
  CHECK(nuc::compute_topology(t, adj).boundary_loops == 2);
}

}  // TEST_SUITE
