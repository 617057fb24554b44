// Isotropic remeshing: topology, features, boundaries and quality on small meshes;
// parameter and input errors; determinism; the quality report itself.
#include "testutil.hpp"
#include <cmath>
#include <vector>

namespace {

using nuc::Code;
using nuc::Index;
using nuc::Mesh;
using nuc::MeshQuality;
using nuc::RemeshParams;
using nuc::Status;
using nuc::Vec3;

const double kPi = 3.14159265358979323846;

nuc::Topology topology_of(const Mesh& m) {
  nuc::Adjacency adj;
  const Status st = nuc::build_adjacency(m, adj);
  REQUIRE_MESSAGE(st.ok(), st.message);
  return nuc::compute_topology(m, adj);
}

struct Segment { Vec3 a, b; };

double dist_to_segment(const Vec3& p, const Segment& s) {
  const Vec3 d = s.b - s.a;
  const double l2 = d.squaredNorm();
  const double t = l2 > 0 ? std::min(1.0, std::max(0.0, (p - s.a).dot(d) / l2)) : 0.0;
  return (s.a + t * d - p).norm();
}
double dist_to_segments(const Vec3& p, const std::vector<Segment>& segs) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& s : segs) best = std::min(best, dist_to_segment(p, s));
  return best;
}

// Edges of a triangle mesh, written by the test itself: boundary edges (one face) and
// sharp edges (dihedral angle above `angle_deg`).
struct EdgeSets { std::vector<Segment> boundary, sharp; };
EdgeSets classify_edges(const Mesh& m, double angle_deg) {
  EdgeSets out;
  nuc::Adjacency adj;
  REQUIRE(nuc::build_adjacency(m, adj).ok());
  const double c = std::cos(angle_deg * kPi / 180);
  for (Index h = 0; h < m.num_halfedges(); ++h) {
    const Index o = adj.opposite[h];
    const Segment s{m.positions[adj.source(m, h)], m.positions[adj.target(m, h)]};
    if (o == nuc::kNone) { out.boundary.push_back(s); continue; }
    if (o < h) continue;
    const Vec3 n1 = m.face_area_vector(adj.face_of[h]).normalized(), n2 = m.face_area_vector(adj.face_of[o]).normalized();
    if (n1.dot(n2) < c) out.sharp.push_back(s);
  }
  return out;
}

// The end points of every output feature/boundary edge lie on the input polylines (within
// tol), their midpoints within mid_tol (chords of curved polylines), and the total length
// is kept. Tolerances in mesh units.
void check_polylines(const std::vector<Segment>& in, const std::vector<Segment>& out, double tol, double mid_tol,
                     const char* what) {
  INFO(what);
  for (const auto& s : out) {
    CHECK(dist_to_segments(s.a, in) < tol);
    CHECK(dist_to_segments(s.b, in) < tol);
    CHECK(dist_to_segments(0.5 * (s.a + s.b), in) < mid_tol);
  }
  double len_in = 0, len_out = 0;
  for (const auto& s : in) len_in += (s.b - s.a).norm();
  for (const auto& s : out) len_out += (s.b - s.a).norm();
  // polyline length kept (a chord per output edge is a little shorter on curved lines)
  CHECK(len_out <= len_in * (1 + 1e-9));
  CHECK(len_out >= len_in * 0.97);
}

bool has_vertex_at(const Mesh& m, const Vec3& p) {
  for (const Vec3& q : m.positions)
    if (q == p) return true;
  return false;
}

// Polyline corners of the input: vertices where != 2 boundary/sharp edges meet, or where
// the polyline turns by more than 60 degrees.
std::vector<Vec3> corners_of(const Mesh& m, double angle_deg) {
  nuc::Adjacency adj;
  REQUIRE(nuc::build_adjacency(m, adj).ok());
  const double c = std::cos(angle_deg * kPi / 180);
  std::vector<std::vector<Index>> nb(size_t(m.num_vertices()));
  for (Index h = 0; h < m.num_halfedges(); ++h) {
    const Index o = adj.opposite[h];
    bool feat = o == nuc::kNone;
    if (!feat && o > h)
      feat = m.face_area_vector(adj.face_of[h]).normalized().dot(m.face_area_vector(adj.face_of[o]).normalized()) < c;
    if (!feat) continue;
    nb[adj.source(m, h)].push_back(adj.target(m, h));
    nb[adj.target(m, h)].push_back(adj.source(m, h));
  }
  std::vector<Vec3> out;
  for (Index v = 0; v < m.num_vertices(); ++v) {
    if (nb[v].empty()) continue;
    bool corner = nb[v].size() != 2;
    if (!corner) {
      const Vec3 d1 = (m.positions[v] - m.positions[nb[v][0]]).normalized();
      const Vec3 d2 = (m.positions[nb[v][1]] - m.positions[v]).normalized();
      corner = d1.dot(d2) < std::cos(60 * kPi / 180);
    }
    if (corner) out.push_back(m.positions[v]);
  }
  return out;
}

struct Expect {
  double in_band = 0.9;       // fraction of edges in [0.8, 4/3] L
  double min_angle = 0;       // degrees
  double hausdorff_L = 0.1;   // two-sided, as a fraction of L
  double valence6 = 0.5;
  double chord_L = 1e-9;      // polyline edge midpoints off the input polyline, fraction of L
};

// Runs remesh and checks everything the issue asks: topology, polylines, corners, quality.
Mesh remesh_and_check(const Mesh& in, double L, const Expect& e, double feature_angle = 60) {
  RemeshParams p;
  p.target_edge_length = L;
  p.feature_angle_deg = feature_angle;
  Mesh out;
  nuc::RemeshReport rep;
  const Status st = nuc::remesh(in, p, out, &rep);
  REQUIRE_MESSAGE(st.ok(), st.message);
  REQUIRE(nuc::validate(out).ok());
  for (Index f = 0; f < out.num_faces(); ++f) REQUIRE(out.face_size(f) == 3);
  const nuc::Topology ti = topology_of(in), to = topology_of(out);
  CHECK(to.components == ti.components);
  CHECK(to.boundary_loops == ti.boundary_loops);
  CHECK(to.genus == ti.genus);
  CHECK(to.isolated_vertices == 0);
  // polylines: boundaries always, sharp edges when enabled
  const EdgeSets ei = classify_edges(in, feature_angle > 0 ? feature_angle : 180);
  const EdgeSets eo = classify_edges(out, feature_angle > 0 ? feature_angle : 180);
  const double diag = (in.bounds().max() - in.bounds().min()).norm();
  check_polylines(ei.boundary, eo.boundary, 1e-9 * diag, e.chord_L * L, "boundary");
  if (feature_angle > 0) check_polylines(ei.sharp, eo.sharp, 1e-9 * diag, e.chord_L * L, "sharp edges");
  if (feature_angle > 0)
    for (const Vec3& c : corners_of(in, feature_angle)) CHECK_MESSAGE(has_vertex_at(out, c), "corner " << c.transpose() << " lost");
  const MeshQuality q = nuc::mesh_quality(out, L, &in, 20000);
  INFO("faces " << q.faces << " in_band " << q.in_band << " min angle " << q.min_angle_deg << " below30 " << q.below_30
                << " valence6 " << q.valence6 << " hausdorff/L " << q.hausdorff() * q.bbox_diagonal / L
                << " mean " << q.edge_mean << " cv " << q.edge_cv);
  CHECK(q.in_band >= e.in_band);
  CHECK(q.min_angle_deg >= e.min_angle);
  CHECK(q.valence6 >= e.valence6);
  CHECK(q.hausdorff() * q.bbox_diagonal <= e.hausdorff_L * L);
  CHECK(q.edge_mean > 0.85);
  CHECK(q.edge_mean < 1.15);
  // the face count follows the area: about area / (sqrt(3)/4 L^2)
  const double expect_faces = in.area() / (std::sqrt(3.0) / 4 * L * L);
  CHECK(q.faces > 0.6 * expect_faces);
  CHECK(q.faces < 1.4 * expect_faces);
  return out;
}

// A subdivided cube [-1,1]^3, n x n quads per side.
Mesh cube(int n) {
  Mesh m;
  auto id_of = [&](const Vec3& p) {
    for (Index i = 0; i < m.num_vertices(); ++i)
      if ((m.positions[i] - p).norm() < 1e-12) return i;
    return m.add_vertex(p);
  };
  for (int axis = 0; axis < 3; ++axis)
    for (int side = -1; side <= 1; side += 2) {
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      auto pt = [&](int i, int j) {
        Vec3 p;
        p[axis] = side; p[u] = -1 + 2.0 * i / n; p[v] = -1 + 2.0 * j / n;
        return id_of(p);
      };
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          if (side > 0) m.add_face({pt(i, j), pt(i + 1, j), pt(i + 1, j + 1), pt(i, j + 1)});
          else m.add_face({pt(i, j), pt(i, j + 1), pt(i + 1, j + 1), pt(i + 1, j)});
        }
    }
  return m;
}

// Polar disk of radius 1 (nr rings, ns sectors) on a gentle saddle, with two holes cut out
// as annular sectors (each hole boundary has four 90-degree corners; the rim is round).
Mesh disk_with_holes(int nr, int ns) {
  Mesh m;
  auto z = [](double x, double y) { return 0.15 * (x * x - y * y); };
  m.add_vertex(Vec3(0, 0, 0));
  for (int i = 1; i <= nr; ++i)
    for (int j = 0; j < ns; ++j) {
      const double r = double(i) / nr, a = 2 * kPi * j / ns;
      m.add_vertex(Vec3(r * std::cos(a), r * std::sin(a), z(r * std::cos(a), r * std::sin(a))));
    }
  auto id = [&](int i, int j) { return i == 0 ? Index(0) : Index(1 + (i - 1) * ns + (j % ns)); };
  auto hole = [&](int i, int j) {  // face in ring band i (between rings i and i+1), sector j
    return (i >= nr / 2 && i < nr / 2 + 2 && j >= 2 && j < ns / 5) ||
           (i >= nr / 3 && i < nr / 3 + 3 && j >= ns / 2 && j < ns / 2 + ns / 6);
  };
  for (int j = 0; j < ns; ++j) m.add_face({id(0, 0), id(1, j), id(1, j + 1)});
  for (int i = 1; i < nr; ++i)
    for (int j = 0; j < ns; ++j)
      if (!hole(i, j)) m.add_face({id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)});
  // drop vertices no face uses (none here, but keep the mesh clean if the holes change)
  return m;
}

// An open sheet folded by 90 degrees along x = 1: a crease meeting the boundary at both
// ends (fandisk-like: a feature line ending on a boundary), rectangular rim with corners.
Mesh folded_sheet(int nx, int ny) {
  return nuctest::grid(nx, ny, 2.0, 1.0, true, [](double, double) { return 0.0; });
}
Mesh fold(const Mesh& flat) {
  Mesh m = flat;
  for (Vec3& p : m.positions) {
    if (p.x() > 1) { const double t = p.x() - 1; p = Vec3(1, p.y(), t); }
  }
  return m;
}

}  // namespace

TEST_SUITE("remesh") {

TEST_CASE("remesh: sphere keeps genus 0 and meets the quality bounds") {
  const Mesh in = nuctest::sphere(32, 16);
  Expect e;
  e.min_angle = 25;
  e.in_band = 0.92;
  e.valence6 = 0.6;
  // the input is a coarse polyhedron (edges ~1.6 L): output chords cut its ridges
  e.hausdorff_L = 0.12;
  remesh_and_check(in, 0.12, e);
}

TEST_CASE("remesh: the final clean-up leaves no small angle on smooth surfaces") {
  // Without the clean-up of the worst triangles these runs end with angles of 27-32 degrees
  // (a few poor local configurations); it must lift them without trading valence away.
  struct Case { Mesh in; double L; };
  const Case cases[] = {{nuctest::sphere(32, 16), 0.12}, {nuctest::sphere(64, 32), 0.1}, {nuctest::torus(48, 16), 0.1}};
  for (const Case& c : cases)
    for (int iterations : {10, 5, 3}) {
      RemeshParams p;
      p.target_edge_length = c.L;
      p.iterations = iterations;
      Mesh out;
      REQUIRE(nuc::remesh(c.in, p, out).ok());
      const MeshQuality q = nuc::mesh_quality(out, c.L, &c.in, 2000);
      INFO("faces " << q.faces << " iterations " << iterations << " min angle " << q.min_angle_deg << " valence6 " << q.valence6);
      CHECK(q.min_angle_deg >= 33);
      CHECK(q.below_30 == 0);
      CHECK(q.valence6 >= 0.8);
      CHECK(q.in_band >= 0.9);
      CHECK(topology_of(out).genus == topology_of(c.in).genus);
    }
}

TEST_CASE("remesh: the clean-up lifts small angles next to creases, with and without features") {
  // A cube remeshed over a range of L. Features off (a CAD part treated as smooth): the
  // creases are not polylines, vertices near them settle on either side and runs ended
  // with needles along a crease (32.3 degrees on cube(9) at L = 0.2 here; 27 at 0.194).
  // Features on: needles against short polyline edges near the corners (22 degrees on
  // cube(8) at L = 0.168), which free-vertex moves alone did not lift. The clean-up now
  // also collapses short edges of needles, slides polyline vertices along their lines
  // and searches around stuck free vertices.
  struct Case { int n; double feature_angle; double min_angle; };
  for (const Case& c : {Case{6, 0, 33}, Case{8, 0, 33}, Case{9, 0, 33}, Case{6, 60, 27}, Case{8, 60, 27}})
    for (int i = 0; i <= 20; ++i) {
      const Mesh in = cube(c.n);
      RemeshParams p;
      p.target_edge_length = 0.2 * (0.6 + 0.8 * i / 20);
      p.feature_angle_deg = c.feature_angle;
      Mesh out;
      REQUIRE(nuc::remesh(in, p, out).ok());
      const MeshQuality q = nuc::mesh_quality(out, p.target_edge_length, &in, 2000);
      INFO("cube(" << c.n << ") features " << c.feature_angle << " L " << p.target_edge_length << " faces " << q.faces
                   << " min angle " << q.min_angle_deg << " in band " << q.in_band);
      CHECK(q.min_angle_deg >= c.min_angle);
      CHECK(q.in_band >= 0.8);  // 0.82 at L = 0.176 on cube(9): its 2/9 edges halve to 0.79 L
      // without features the cube corners get cut (by up to about 0.9 L): a loose bound
      const double h = q.hausdorff() * q.bbox_diagonal;
      if (c.feature_angle > 0) CHECK(h <= 1e-6);
      else CHECK(h <= p.target_edge_length);
      const nuc::Topology t = topology_of(out);
      CHECK(t.components == 1);
      CHECK(t.genus == 0);
      CHECK(t.isolated_vertices == 0);
    }
}

TEST_CASE("remesh: the clean-up flips a pair below 25 degrees to 30 even against valence") {
  // A faceted torus (24 x 8 quads) with features at 20 degrees: rings of polylines every
  // 45 degrees round the tube, short runs (4 iterations). Polyline vertices keep odd
  // valences here, and the clean-up refused flips that lifted pairs from 23-26 degrees to
  // over 30 because they worsened a valence; runs ended at 23.3 degrees (L = 0.0533).
  const Mesh in = nuctest::torus(24, 8);
  for (int i = 0; i <= 9; ++i) {
    RemeshParams p;
    p.target_edge_length = 0.1 * (0.4 + i / 30.0);
    p.feature_angle_deg = 20;
    p.iterations = 4;
    Mesh out;
    REQUIRE(nuc::remesh(in, p, out).ok());
    const MeshQuality q = nuc::mesh_quality(out, p.target_edge_length, &in, 2000);
    INFO("L " << p.target_edge_length << " faces " << q.faces << " min angle " << q.min_angle_deg << " valence6 " << q.valence6);
    CHECK(q.min_angle_deg >= 30);
    CHECK(q.below_30 == 0);
    CHECK(q.valence6 >= 0.65);
    CHECK(q.hausdorff() * q.bbox_diagonal <= 0.2 * p.target_edge_length);  // the quads are not planar: ~0.1 L
    CHECK(topology_of(out).genus == 1);
  }
}

// Distance from x to the surface of m.
double distance_to(const Mesh& m, const Vec3& x) {
  std::vector<std::array<Index, 3>> tris;
  m.triangulate(tris);
  nuc::TriangleTree tree;
  tree.build(m.positions, tris);
  return std::sqrt(tree.closest(x).dist2);
}

TEST_CASE("remesh: blunt tips without features keep the output near them") {
  // Spheres with the pole pulled out by 15-25% (angle sums at the tip ~ 260-300 degrees),
  // features off: the chords around the tip cut it by 0.54-0.8 L unless the final pass
  // puts an output vertex on input vertices missed by more than L/2. Whether one split
  // there passes the pass's angle checks depends on the local mesh (which differs between
  // platforms: the sphere's sines and cosines do), so the bound is on most of the cases.
  int near = 0, cases = 0;
  for (double pull : {1.15, 1.2, 1.25})
    for (double L : {0.15, 0.18, 0.21}) {
      Mesh in = nuctest::sphere(32, 16);
      Index top = 0;
      for (Index v = 0; v < in.num_vertices(); ++v)
        if (in.positions[v].z() > in.positions[top].z()) top = v;
      const Vec3 tip = in.positions[top] * pull;
      in.positions[top] = tip;
      RemeshParams p;
      p.target_edge_length = L;
      p.feature_angle_deg = 0;
      Mesh out;
      REQUIRE(nuc::remesh(in, p, out).ok());
      const MeshQuality q = nuc::mesh_quality(out, L, &in, 2000);
      const double d = distance_to(out, tip);
      INFO("pull " << pull << " L " << L << " faces " << q.faces << " tip to output " << d / L << " L, min angle "
                   << q.min_angle_deg);
      CHECK(q.min_angle_deg >= 30);
      CHECK(q.in_band >= 0.9);
      CHECK(topology_of(out).genus == 0);
      ++cases;
      if (d <= 0.5 * L) ++near;
    }
  INFO(near << " of " << cases << " tips within L/2 of the output");
  CHECK(near >= 7);  // without the final pass: 4 of 9 (x86-64); with it 9 of 9 (x86-64), 8 of 9 (armhf)
}

// A sheet bent by 90 degrees around a round fillet of radius r (arc length 1 + r pi/2 + 1,
// width 1), finely triangulated: no edge is sharp, so nothing tells the remesher the
// fillet is there. A chord of length L across it sags by r - sqrt(r^2 - L^2/4), 0.2 L
// for r = 0.7 L.
Mesh fillet_sheet(double r, int nx, int ns) {
  const double flat = 0.5, arc = r * kPi / 2, total = 2 * flat + arc;
  Mesh m = nuctest::grid(nx, ns, 1.0, total, true, [](double, double) { return 0.0; });
  for (Vec3& p : m.positions) {
    const double s = p.y();
    double y, z;
    if (s < flat) { y = s - flat; z = 0; }
    else if (s < flat + arc) { const double a = (s - flat) / r; y = r * std::sin(a); z = r * (1 - std::cos(a)); }
    else { y = r; z = r + (s - flat - arc); }
    p = Vec3(p.x(), y, z);
  }
  return m;
}

TEST_CASE("remesh: tight fillets without features: near misses get an output vertex moved towards them") {
  // The final pass moves a free output vertex onto (or 3/4, 1/2 of the way towards) input
  // vertices the output misses by more than L/6, where the fan keeps its angles (35 degrees,
  // or what it had), its length band and its coverage of the surface. Measured on the input
  // vertices away from the open ends (whose boundary chords cut the arc anyway). Without
  // that step the worst input vertex is 0.20-0.28 L off (the two r = 0.6 L cases: 0.27 and
  // 0.28 L, the chord's full sag); with it 0.20-0.24 L (x86-64). The moves are local, and
  // a fillet that tight needs a row of vertices along it, which single moves do not make.
  double worst_all = 0;
  for (double rL : {0.6, 0.7, 0.8})
    for (double L : {0.1, 0.12}) {
      const Mesh in = fillet_sheet(rL * L, 40, 60);
      RemeshParams p;
      p.target_edge_length = L;
      Mesh out;
      REQUIRE(nuc::remesh(in, p, out).ok());
      std::vector<std::array<Index, 3>> tris;
      out.triangulate(tris);
      nuc::TriangleTree tree;
      tree.build(out.positions, tris);
      double worst = 0;
      for (const Vec3& x : in.positions)
        if (x.x() > 0.2 && x.x() < 0.8) worst = std::max(worst, std::sqrt(tree.closest(x).dist2));
      const MeshQuality q = nuc::mesh_quality(out, L, &in, 2000);
      INFO("r " << rL << " L, L " << L << ": worst input vertex " << worst / L << " L off the output, min angle "
                << q.min_angle_deg << ", in band " << q.in_band);
      CHECK(q.min_angle_deg >= 25);
      CHECK(q.in_band >= 0.9);
      CHECK(topology_of(out).genus == 0);
      worst_all = std::max(worst_all, worst / L);
    }
  INFO("worst input vertex over all fillets " << worst_all << " L off the output");
  CHECK(worst_all < 0.26);
}

// A flat square (24 x 24 cells) with a short ridge in the middle whose fold fades out at
// both ends: a feature chain of about 0.08 with two free ends.
Mesh ridge_plate() {
  const double h = 1.0 / 24, lift = h * std::tan(50 * kPi / 180);
  return nuctest::grid(24, 24, 1.0, 1.0, true, [&](double x, double y) {
    const double along = std::max(0.0, 1 - std::abs(x - 0.5) / 0.1), across = std::max(0.0, 1 - std::abs(y - 0.5) / h);
    return lift * along * across;
  });
}

TEST_CASE("remesh: a feature fragment shorter than 0.8 L with free ends is not kept") {
  const Mesh in = ridge_plate();
  // the input holds such a fragment at the 60 degree threshold: kept at a fine L
  RemeshParams p;
  p.target_edge_length = 0.03;
  Mesh out;
  nuc::RemeshReport rep;
  REQUIRE(nuc::remesh(in, p, out, &rep).ok());
  INFO("fine: " << rep.feature_edges << " feature edges, " << rep.polylines << " polylines, " << rep.corners << " corners");
  CHECK(rep.feature_edges >= 2);
  CHECK(rep.polylines == 5);  // the ridge and the four sides of the boundary
  // coarse: the fragment (~0.08) is below 0.8 L = 0.12 and is smoothed like the rest
  p.target_edge_length = 0.15;
  REQUIRE(nuc::remesh(in, p, out, &rep).ok());
  const MeshQuality q = nuc::mesh_quality(out, p.target_edge_length, &in, 2000);
  INFO("coarse: " << rep.feature_edges << " feature edges, faces " << q.faces << " in band " << q.in_band
                  << " min angle " << q.min_angle_deg);
  CHECK(rep.feature_edges == 0);
  CHECK(rep.polylines == 4);
  CHECK(rep.boundary_edges == 96);
  CHECK(q.edge_min >= 0.5);
  CHECK(topology_of(out).boundary_loops == 1);
}

TEST_CASE("remesh: torus (quads) keeps genus 1") {
  const Mesh in = nuctest::torus(48, 16);
  Expect e;
  e.min_angle = 25;
  e.in_band = 0.92;
  e.valence6 = 0.6;
  e.hausdorff_L = 0.15;  // coarse input tube (16 sides of ~2 L)
  remesh_and_check(in, 0.06, e);
}

TEST_CASE("remesh: coarsening a fine sphere") {
  const Mesh in = nuctest::sphere(64, 32);
  Expect e;
  e.min_angle = 25;
  e.in_band = 0.92;
  e.hausdorff_L = 0.08;
  remesh_and_check(in, 0.2, e);
}

TEST_CASE("remesh: open disk with two holes keeps its boundary loops and corners") {
  const Mesh in = disk_with_holes(16, 48);
  const nuc::Topology t = topology_of(in);
  REQUIRE(t.boundary_loops == 3);
  Expect e;
  e.min_angle = 15;
  e.hausdorff_L = 0.05;
  e.chord_L = 0.04;  // round rim and hole arcs (R >= 1/3): chord sagitta L^2 / 8R <= L / 44
  remesh_and_check(in, 0.06, e);
}

TEST_CASE("remesh: a target about the size of the holes still keeps loops and corners") {
  // coarse: the hole boundaries get only a few edges each, collapses happen everywhere
  const Mesh in = disk_with_holes(16, 48);
  Expect e;
  e.in_band = 0.8;
  e.min_angle = 5;
  e.valence6 = 0.3;
  e.hausdorff_L = 0.1;
  e.chord_L = 0.15;
  remesh_and_check(in, 0.2, e);
}

// A flat plate [0,1]^2 of 40 x 40 cells (triangles) with holes cut out: `small` single
// cells (perimeter 0.1), `medium` 2 x 2 blocks (0.2) and one 6 x 6 block (0.6).
Mesh holed_plate(int small, int medium) {
  const Mesh g = nuctest::flat_grid(40, 40);
  std::vector<char> cut(size_t(40 * 40), 0);
  for (int k = 0; k < small; ++k) cut[size_t((4 + 6 * k) + 40 * 4)] = 1;
  for (int k = 0; k < medium; ++k)
    for (int di = 0; di < 2; ++di)
      for (int dj = 0; dj < 2; ++dj) cut[size_t((4 + 8 * k + di) + 40 * (12 + dj))] = 1;
  for (int di = 0; di < 6; ++di)
    for (int dj = 0; dj < 6; ++dj) cut[size_t((20 + di) + 40 * (24 + dj))] = 1;
  Mesh m;
  m.positions = g.positions;
  for (Index f = 0; f < g.num_faces(); ++f)
    if (!cut[size_t(f / 2)]) m.add_face(g.face_begin(f), g.face_size(f));
  return m;
}

TEST_CASE("remesh: fill_holes_perimeter closes the holes up to that perimeter, and only those") {
  const Mesh in = holed_plate(5, 3);
  REQUIRE(topology_of(in).boundary_loops == 1 + 5 + 3 + 1);
  const Mesh copy = in;
  RemeshParams p;
  p.target_edge_length = 0.08;
  Mesh out;
  nuc::RemeshReport rep;
  // perimeters 0.1, 0.2, 0.6: 0.25 closes the 8 smaller ones
  p.fill_holes_perimeter = 0.25;
  REQUIRE(nuc::remesh(in, p, out, &rep).ok());
  CHECK(rep.holes_filled == 8);
  nuc::Topology t = topology_of(out);
  CHECK(t.boundary_loops == 2);
  CHECK(t.components == 1);
  CHECK(t.genus == 0);
  CHECK(in.positions == copy.positions);
  CHECK(in.face_indices == copy.face_indices);
  // the output covers the closed holes: nearly the plate's area less the big hole's
  CHECK(out.area() == doctest::Approx(1.0 - 0.15 * 0.15).epsilon(0.01));
  const MeshQuality q = nuc::mesh_quality(out, 0.08);
  CHECK(q.in_band >= 0.85);
  CHECK(q.min_angle_deg >= 20);
  // any perimeter: every hole, but never the plate's own rim (its longest loop)
  p.fill_holes_perimeter = 1e9;
  REQUIRE(nuc::remesh(in, p, out, &rep).ok());
  CHECK(rep.holes_filled == 9);
  CHECK(topology_of(out).boundary_loops == 1);
  CHECK(out.area() == doctest::Approx(1.0).epsilon(0.01));
  // 0 keeps every hole
  p.fill_holes_perimeter = 0;
  REQUIRE(nuc::remesh(in, p, out, &rep).ok());
  CHECK(rep.holes_filled == 0);
  CHECK(topology_of(out).boundary_loops == 10);
  // bad values are named
  for (double bad : {-1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    p.fill_holes_perimeter = bad;
    const Status st = nuc::remesh(in, p, out);
    CHECK(st.code == Code::invalid_argument);
    CHECK(st.message.find("fill_holes_perimeter") != std::string::npos);
  }
}

TEST_CASE("remesh: fill_ragged_holes_perimeter closes ragged rims only") {
  // a 40 x 40 plate with a 2 x 2 square hole (its rim turns by 2 pi) and a staircase of 5
  // cells (12 right-angle turns either way, 5 pi); both are shorter than the ragged limit,
  // only the staircase is ragged
  const Mesh g = nuctest::flat_grid(40, 40);
  std::vector<char> cut(size_t(40 * 40), 0);
  for (int di = 0; di < 2; ++di)
    for (int dj = 0; dj < 2; ++dj) cut[size_t((8 + di) + 40 * (8 + dj))] = 1;
  for (const auto& c : {std::pair<int, int>{20, 20}, {21, 20}, {21, 21}, {22, 21}, {22, 22}})
    cut[size_t(c.first + 40 * c.second)] = 1;
  Mesh in;
  in.positions = g.positions;
  for (Index f = 0; f < g.num_faces(); ++f)
    if (!cut[size_t(f / 2)]) in.add_face(g.face_begin(f), g.face_size(f));
  REQUIRE(topology_of(in).boundary_loops == 3);
  RemeshParams p;
  p.target_edge_length = 0.06;
  p.fill_ragged_holes_perimeter = 1e9;
  Mesh out;
  nuc::RemeshReport rep;
  REQUIRE(nuc::remesh(in, p, out, &rep).ok());
  CHECK(rep.holes_filled == 1);
  CHECK(topology_of(out).boundary_loops == 2);
  // the area closed is the staircase's (5 cells), not the square's (4)
  CHECK(out.area() == doctest::Approx(1.0 - 4 * 0.025 * 0.025).epsilon(1e-3));
  p.fill_holes_perimeter = 1e9;  // any hole
  REQUIRE(nuc::remesh(in, p, out, &rep).ok());
  CHECK(rep.holes_filled == 2);
  p.fill_ragged_holes_perimeter = -1;
  CHECK(nuc::remesh(in, p, out).code == Code::invalid_argument);
}

TEST_CASE("remesh: a closed hole's fan makes no feature, even where its rim is sharp") {
  // a cone of slope 70 degrees cut off at r = 0.2: the fan closing the top is flat, 70
  // degrees off the faces around it, which the feature test (60) would otherwise keep
  Mesh m;
  const int nr = 12, ns = 32;
  const double slope = std::tan(70 * kPi / 180);
  for (int i = 0; i <= nr; ++i)
    for (int j = 0; j < ns; ++j) {
      const double r = 0.2 + 0.8 * i / nr, a = 2 * kPi * j / ns;
      m.add_vertex(Vec3(r * std::cos(a), r * std::sin(a), slope * (1 - r)));
    }
  auto id = [&](int i, int j) { return Index(i * ns + (j % ns)); };
  for (int i = 0; i < nr; ++i)
    for (int j = 0; j < ns; ++j) m.add_face({id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)});
  REQUIRE(topology_of(m).boundary_loops == 2);
  RemeshParams p;
  p.target_edge_length = 0.15;
  p.fill_holes_perimeter = 2.0;  // the top rim is 1.26 long, the base 6.28
  Mesh out;
  nuc::RemeshReport rep;
  REQUIRE(nuc::remesh(m, p, out, &rep).ok());
  CHECK(rep.holes_filled == 1);
  CHECK(rep.feature_edges == 0);
  CHECK(rep.patches == 1);
  const nuc::Topology t = topology_of(out);
  CHECK(t.boundary_loops == 1);
  CHECK(t.genus == 0);
}

TEST_CASE("remesh: corner_scale keeps corners an edge apart on a ragged boundary") {
  // a plate whose bottom edge is a sawtooth (60 teeth turning by about 80 degrees each):
  // every tooth is a corner, and fixed corners 1/60 apart force edges far below L
  Mesh in = nuctest::flat_grid(60, 60);
  for (int i = 1; i < 60; i += 2) in.positions[Index(i)].y() = -0.012;
  const double L = 0.1;
  RemeshParams p;
  p.target_edge_length = L;
  Mesh plain, scaled;
  nuc::RemeshReport rp, rs;
  REQUIRE(nuc::remesh(in, p, plain, &rp).ok());
  p.corner_scale = L;
  REQUIRE(nuc::remesh(in, p, scaled, &rs).ok());
  // the same plate with a straight edge
  Mesh straight;
  p.corner_scale = 0;
  REQUIRE(nuc::remesh(nuctest::flat_grid(60, 60), p, straight).ok());
  INFO("corners " << rp.corners << " -> " << rs.corners << ", faces " << plain.num_faces() << " -> " << scaled.num_faces()
                  << " (straight edge: " << straight.num_faces() << ")");
  CHECK(rp.corners >= 30);
  CHECK(rs.corners <= 4 + 11);
  CHECK(plain.num_faces() > 1.1 * straight.num_faces());
  CHECK(scaled.num_faces() < 1.05 * straight.num_faces());
  // the plate's own corners are kept: exactly at the top, within a tooth at the bottom
  // (where the first tooth turns about as much at the scale of L as the corner itself)
  for (const Vec3& c : {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(1, 1, 0)}) {
    double nearest = 1;
    for (const Vec3& q : scaled.positions) nearest = std::min(nearest, (q - c).norm());
    CHECK_MESSAGE(nearest <= (c.y() > 0 ? 1e-12 : 0.025), "corner " << c.transpose() << ": nearest output vertex " << nearest);
  }
  const MeshQuality q = nuc::mesh_quality(scaled, L);
  CHECK(q.in_band >= 0.85);
  CHECK(topology_of(scaled).boundary_loops == 1);
  p.corner_scale = -1;
  CHECK(nuc::remesh(in, p, scaled).code == Code::invalid_argument);
}

TEST_CASE("remesh: corner_scale spaces boundary corners only, not a feature polyline's") {
  // An L-shaped part: the sawtooth plate above, and a wall folded up by 90 degrees along its
  // sawtooth edge. The fold is a feature polyline whose every tooth (turning by 71.5
  // degrees) is a corner of the part's shape; the wall's free top edge is the same
  // sawtooth, but a boundary, whose teeth corner_scale may drop.
  Mesh in = nuctest::flat_grid(60, 60);
  for (int i = 1; i < 60; i += 2) in.positions[Index(i)].y() = -0.012;
  const int rows = 6;
  const double wall = 0.3;
  for (int k = 1; k <= rows; ++k)
    for (int i = 0; i <= 60; ++i) in.add_vertex(Vec3(i / 60.0, in.positions[Index(i)].y(), wall * k / rows));
  auto id = [&](int i, int k) { return k == 0 ? Index(i) : Index(61 * 61 + 61 * (k - 1) + i); };
  for (int k = 1; k <= rows; ++k)
    for (int i = 0; i < 60; ++i) in.add_face({id(i + 1, k - 1), id(i, k - 1), id(i, k), id(i + 1, k)});
  REQUIRE(topology_of(in).boundary_loops == 1);
  const double L = 0.1;
  RemeshParams p;
  p.target_edge_length = L;
  p.feature_angle_deg = 80;  // the fold (90) is a feature, the wall's seams at the teeth (71.5) are not
  p.corner_scale = L;
  Mesh out;
  nuc::RemeshReport rep;
  REQUIRE(nuc::remesh(in, p, out, &rep).ok());
  auto kept = [&](const Vec3& c) {
    for (const Vec3& q : out.positions)
      if ((q - c).norm() <= 1e-12) return true;
    return false;
  };
  int fold = 0, top = 0;
  for (int i = 0; i <= 60; ++i) {
    fold += kept(in.positions[id(i, 0)]);
    top += kept(in.positions[id(i, rows)]);
  }
  INFO("fold vertices kept " << fold << " of 61, top edge " << top << " of 61, corners " << rep.corners);
  CHECK(fold == 61);
  CHECK(top <= 20);
  const nuc::Topology t = topology_of(out);
  CHECK(t.boundary_loops == 1);
  CHECK(t.components == 1);
}

TEST_CASE("remesh: cube keeps its 12 sharp edges and 8 corners") {
  const Mesh in = cube(6);
  Expect e;
  e.min_angle = 20;
  e.hausdorff_L = 1e-6;  // planar faces, exact edges: nothing to lose
  e.valence6 = 0.5;
  const Mesh out = remesh_and_check(in, 0.2, e);
  const EdgeSets eo = classify_edges(out, 60);
  CHECK(eo.boundary.empty());
  // all output vertices on the cube surface
  for (const Vec3& p : out.positions) CHECK(std::abs(p.cwiseAbs().maxCoeff() - 1) < 1e-9);
}

TEST_CASE("remesh: a crease meeting the boundary (fandisk-like)") {
  const Mesh in = fold(folded_sheet(20, 10));
  Expect e;
  e.min_angle = 20;
  e.hausdorff_L = 1e-6;
  remesh_and_check(in, 0.07, e);
  SUBCASE("coarser than the input") { remesh_and_check(in, 0.15, e); }
}

TEST_CASE("remesh: feature_angle 0 disables features but keeps boundaries") {
  const Mesh in = fold(folded_sheet(20, 10));
  RemeshParams p;
  p.target_edge_length = 0.1;
  p.feature_angle_deg = 0;
  Mesh out;
  REQUIRE(nuc::remesh(in, p, out).ok());
  const nuc::Topology ti = topology_of(in), to = topology_of(out);
  CHECK(to.boundary_loops == ti.boundary_loops);
  CHECK(to.genus == ti.genus);
  const EdgeSets ei = classify_edges(in, 180), eo = classify_edges(out, 180);
  check_polylines(ei.boundary, eo.boundary, 1e-9, 1e-9, "boundary");
}

TEST_CASE("remesh: deterministic") {
  const Mesh in = nuctest::torus(32, 12);
  RemeshParams p;
  p.target_edge_length = 0.08;
  Mesh a, b;
  REQUIRE(nuc::remesh(in, p, a).ok());
  REQUIRE(nuc::remesh(in, p, b).ok());
  REQUIRE(a.num_vertices() == b.num_vertices());
  CHECK(a.face_indices == b.face_indices);
  bool same = true;
  for (Index i = 0; i < a.num_vertices(); ++i) same = same && a.positions[i] == b.positions[i];
  CHECK(same);
}

TEST_CASE("remesh: input is not modified and iterations = 0 returns the triangulated input") {
  const Mesh in = nuctest::torus(16, 8);
  const Mesh copy = in;
  RemeshParams p;
  p.target_edge_length = 0.1;
  p.iterations = 0;
  Mesh out;
  REQUIRE(nuc::remesh(in, p, out).ok());
  CHECK(in.positions == copy.positions);
  CHECK(in.face_indices == copy.face_indices);
  CHECK(out.num_faces() == 2 * in.num_faces());
  CHECK(out.positions == in.positions);
}

TEST_CASE("remesh: bad parameters fail before any work, naming the parameter") {
  const Mesh in = nuctest::sphere(8, 4);
  Mesh out;
  RemeshParams p;
  Status st;
  for (double L : {0.0, -1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    p.target_edge_length = L;
    st = nuc::remesh(in, p, out);
    CHECK(st.code == Code::invalid_argument);
    CHECK(st.message.find("target_edge_length") != std::string::npos);
  }
  p.target_edge_length = 0.1;
  p.iterations = -1;
  CHECK(nuc::remesh(in, p, out).code == Code::invalid_argument);
  p.iterations = 10;
  p.feature_angle_deg = 200;
  CHECK(nuc::remesh(in, p, out).code == Code::invalid_argument);
  p.feature_angle_deg = 60;
  p.corner_angle_deg = 0;
  st = nuc::remesh(in, p, out);
  CHECK(st.code == Code::invalid_argument);
  CHECK(st.message.find("corner_angle_deg") != std::string::npos);
  p.corner_angle_deg = 60;
  // a tiny L would need ~1e12 faces: refused by the budget estimate at once
  p.target_edge_length = 1e-5;
  st = nuc::remesh(in, p, out);
  CHECK(st.code == Code::budget_exceeded);
  CHECK(st.message.find("max_faces") != std::string::npos);
  p.target_edge_length = 0.05;
  p.max_faces = 100;
  CHECK(nuc::remesh(in, p, out).code == Code::budget_exceeded);
}

TEST_CASE("remesh: invalid meshes are refused with the validation message") {
  Mesh m;  // three triangles on one edge
  m.add_vertex(Vec3(0, 0, 0)); m.add_vertex(Vec3(1, 0, 0));
  m.add_vertex(Vec3(0, 1, 0)); m.add_vertex(Vec3(0, -1, 0)); m.add_vertex(Vec3(0, 0, 1));
  m.add_face({0, 1, 2}); m.add_face({1, 0, 3}); m.add_face({0, 1, 4});
  RemeshParams p;
  p.target_edge_length = 0.2;
  Mesh out;
  Status st = nuc::remesh(m, p, out);
  CHECK(st.code == Code::invalid_mesh);
  CHECK(st.message.find("non-manifold") != std::string::npos);
  Mesh empty;
  st = nuc::remesh(empty, p, out);
  CHECK(st.code == Code::invalid_mesh);
}

TEST_CASE("remesh: triangle meshes get every face check of validate()") {
  // remesh() checks plain triangle meshes itself (faster than validate()) and leaves edges
  // and fans to its own build: each defect must still be refused with validate()'s message.
  RemeshParams p;
  p.target_edge_length = 0.2;
  Mesh out;
  auto refused = [&](const Mesh& m, const char* words) {
    const Status st = nuc::remesh(m, p, out);
    INFO(st.message);
    CHECK(st.code == Code::invalid_mesh);
    CHECK(st.message.find(words) != std::string::npos);
  };
  const Mesh good = nuctest::sphere(8, 4);
  REQUIRE(nuc::remesh(good, p, out).ok());
  Mesh pillow;  // one triangle twice, opposite orientations: a closed two-face "surface"
  pillow.add_vertex(Vec3(0, 0, 0)); pillow.add_vertex(Vec3(1, 0, 0)); pillow.add_vertex(Vec3(0, 1, 0));
  pillow.add_face({0, 1, 2}); pillow.add_face({0, 2, 1});
  refused(pillow, "duplicates");
  Mesh nan = good;
  nan.positions[3].y() = std::nan("");
  refused(nan, "non-finite");
  Mesh flat = good;  // two corners of a triangle at one point: exactly zero area
  const Index* f0 = flat.face_begin(0);
  flat.positions[f0[2]] = flat.positions[f0[0]];
  refused(flat, "zero area");
  Mesh bad_index = good;
  bad_index.face_indices[4] = bad_index.num_vertices() + 2;
  refused(bad_index, "out of range");
  Mesh repeated = good;
  repeated.face_indices[5] = repeated.face_indices[4];
  refused(repeated, "repeats vertex");
}

TEST_CASE("remesh: progress callback can cancel") {
  const Mesh in = nuctest::sphere(16, 8);
  RemeshParams p;
  p.target_edge_length = 0.2;
  int calls = 0;
  p.progress = [&](const char*, double) { return ++calls < 3; };
  Mesh out;
  CHECK(nuc::remesh(in, p, out).code == Code::cancelled);
  CHECK(calls == 3);
}

TEST_CASE("mesh_quality: figures of a known grid") {
  const Mesh g = nuctest::flat_grid(10, 10, true);  // right isosceles triangles, legs 0.1
  const MeshQuality q = nuc::mesh_quality(g, 0.1, &g, 1000);
  CHECK(q.faces == 200);
  CHECK(q.edges == 320);
  CHECK(q.in_band == doctest::Approx(220.0 / 320.0));
  CHECK(q.min_angle_deg == doctest::Approx(45));
  CHECK(q.max_angle_deg == doctest::Approx(90));
  CHECK(q.below_30 == 0);
  CHECK(q.edge_min == doctest::Approx(1));
  CHECK(q.edge_max == doctest::Approx(std::sqrt(2.0)));
  CHECK(q.edge_mean == doctest::Approx((220 + 100 * std::sqrt(2.0)) / 320));
  // interior vertices of this grid have valence 6 (4 axis + 2 diagonal neighbours)
  CHECK(q.interior_vertices == 81);
  CHECK(q.valence6 == doctest::Approx(1));
  CHECK(q.hausdorff() == doctest::Approx(0).epsilon(1e-12));
  Mesh lifted = g;
  for (Vec3& p : lifted.positions) p.z() += 0.01;
  const MeshQuality q2 = nuc::mesh_quality(lifted, 0.1, &g, 1000);
  CHECK(q2.hausdorff_mesh_to_ref * q2.bbox_diagonal == doctest::Approx(0.01));
  CHECK(q2.hausdorff_ref_to_mesh * q2.bbox_diagonal == doctest::Approx(0.01));
}

}  // TEST_SUITE
