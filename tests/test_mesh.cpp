#include "testutil.hpp"

using namespace nuc;
using nuctest::flat_grid;

TEST_SUITE("mesh") {

TEST_CASE("adjacency: twins on a grid, boundary on the rim") {
  const Mesh m = flat_grid(3, 2, false);
  Adjacency adj;
  REQUIRE(build_adjacency(m, adj).ok());
  Index boundary = 0;
  for (Index h = 0; h < m.num_halfedges(); ++h) {
    if (adj.opposite[h] == kNone) { ++boundary; continue; }
    CHECK(adj.opposite[adj.opposite[h]] == h);
    CHECK(adj.source(m, adj.opposite[h]) == adj.target(m, h));
  }
  CHECK(boundary == 2 * (3 + 2));
}

TEST_CASE("topology: grid, sphere, torus, double torus, holes, two components") {
  struct Case { const char* name; Mesh m; Index comps, loops; int genus, chi; };
  Mesh holes = flat_grid(6, 6, false);
  {
    Mesh h; h.positions = holes.positions;
    for (Index f = 0; f < holes.num_faces(); ++f)
      if (f != 7 && f != 27) h.add_face(holes.face_begin(f), holes.face_size(f));
    holes = h;
  }
  std::vector<Case> cases{
      {"grid", flat_grid(4, 3), 1, 1, 0, 1},
      {"sphere", nuctest::sphere(12, 8), 1, 0, 0, 2},
      {"torus", nuctest::torus(12, 8), 1, 0, 1, 0},
      {"double torus", nuctest::double_torus(), 1, 0, 2, -2},
      {"grid with two holes", holes, 1, 3, 0, -1},
      {"two components", nuctest::disjoint_union(flat_grid(2, 2), nuctest::sphere(6, 4), Vec3(5, 0, 0)), 2, 1, 0, 3},
  };
  for (const auto& c : cases) {
    CAPTURE(c.name);
    REQUIRE(validate(c.m).ok());
    Adjacency adj;
    REQUIRE(build_adjacency(c.m, adj).ok());
    const Topology t = compute_topology(c.m, adj);
    CHECK(t.components == c.comps);
    CHECK(t.boundary_loops == c.loops);
    CHECK(t.genus == c.genus);
    CHECK(t.euler_characteristic == c.chi);
  }
}

TEST_CASE("validate: each problem is named") {
  auto first = [](const Mesh& m) {
    const ValidationReport r = validate(m);
    return r.problems.empty() ? std::string() : r.problems[0].message;
  };
  auto kind = [](const Mesh& m) { return validate(m).problems.at(0).kind; };
  SUBCASE("empty") {
    Mesh m;
    CHECK(kind(m) == ProblemKind::empty_mesh);
  }
  SUBCASE("index out of range") {
    Mesh m = flat_grid(1, 1);
    m.face_indices[4] = 99;
    CHECK(kind(m) == ProblemKind::bad_index);
    CHECK(first(m).find("face 1") != std::string::npos);
    CHECK(first(m).find("99") != std::string::npos);
  }
  SUBCASE("negative index") {
    Mesh m = flat_grid(1, 1);
    m.face_indices[0] = -3;
    CHECK(kind(m) == ProblemKind::bad_index);
    CHECK(first(m).find("-3") != std::string::npos);
  }
  SUBCASE("NaN coordinate") {
    Mesh m = flat_grid(1, 1);
    m.positions[2].y() = std::numeric_limits<double>::quiet_NaN();
    CHECK(kind(m) == ProblemKind::non_finite_coordinate);
    CHECK(first(m).find("vertex 2") != std::string::npos);
  }
  SUBCASE("Inf coordinate") {
    Mesh m = flat_grid(1, 1);
    m.positions[0].x() = std::numeric_limits<double>::infinity();
    CHECK(kind(m) == ProblemKind::non_finite_coordinate);
  }
  SUBCASE("fewer than 3 distinct vertices") {
    Mesh m = flat_grid(1, 1);
    m.add_face({0, 1, 1});
    CHECK(kind(m) == ProblemKind::degenerate_face);
    CHECK(first(m).find("face 2") != std::string::npos);
    Mesh two = flat_grid(1, 1);
    two.add_face({0, 1});
    CHECK(kind(two) == ProblemKind::degenerate_face);
  }
  SUBCASE("duplicate face") {
    Mesh m = flat_grid(2, 1);
    m.add_face({m.face_vertex(0, 0), m.face_vertex(0, 2), m.face_vertex(0, 1)});
    const ValidationReport r = validate(m);
    REQUIRE(!r.ok());
    bool found = false;
    for (const auto& p : r.problems) found |= p.kind == ProblemKind::duplicate_face;
    CHECK(found);
  }
  SUBCASE("non-manifold edge") {
    Mesh m;
    for (int i = 0; i < 5; ++i) m.add_vertex(Vec3(i == 2, i == 3, i == 4));
    m.positions[0] = Vec3(0, 0, 0); m.positions[1] = Vec3(1, 0, 0);
    m.positions[2] = Vec3(0, 1, 0); m.positions[3] = Vec3(0, -1, 0); m.positions[4] = Vec3(0, 0, 1);
    m.add_face({0, 1, 2}); m.add_face({1, 0, 3}); m.add_face({0, 1, 4});
    CHECK(kind(m) == ProblemKind::non_manifold_edge);
    CHECK(first(m).find("edge (0, 1)") != std::string::npos);
  }
  SUBCASE("non-manifold vertex (bow tie)") {
    Mesh m;
    m.add_vertex(Vec3(0, 0, 0));
    m.add_vertex(Vec3(1, 0, 0)); m.add_vertex(Vec3(1, 1, 0));
    m.add_vertex(Vec3(-1, 0, 0)); m.add_vertex(Vec3(-1, -1, 0));
    m.add_face({0, 1, 2}); m.add_face({0, 3, 4});
    CHECK(kind(m) == ProblemKind::non_manifold_vertex);
    CHECK(first(m).find("vertex 0") != std::string::npos);
  }
  SUBCASE("inconsistent orientation") {
    Mesh m = flat_grid(2, 1);
    std::reverse(m.face_indices.begin() + m.face_offsets[1], m.face_indices.begin() + m.face_offsets[2]);
    CHECK(kind(m) == ProblemKind::inconsistent_orientation);
    // a flipped face can be flipped back: not called non-orientable
    CHECK(first(m).find("not orientable") == std::string::npos);
  }
  SUBCASE("status summarises") {
    Mesh m = flat_grid(1, 1);
    m.face_indices[0] = 50; m.face_indices[3] = 60;
    const Status st = validate(m).status();
    CHECK(st.code == Code::invalid_mesh);
    CHECK(st.message.find("more problem") != std::string::npos);
  }
}

TEST_CASE("repair: welds, drops, orients, reports; input untouched") {
  Mesh m = flat_grid(3, 3);
  // split the mesh into a soup: every triangle gets its own corners
  Mesh soup;
  for (Index f = 0; f < m.num_faces(); ++f) {
    Index c[3];
    for (int i = 0; i < 3; ++i) c[i] = soup.add_vertex(m.positions[m.face_vertex(f, i)]);
    if (f % 3 == 1) std::swap(c[1], c[2]);   // flip some faces
    soup.add_face(c, 3);
  }
  soup.add_face({0, 1, 1});                  // degenerate
  soup.add_face({0, 1, 2});                  // duplicate of face 0
  const Mesh before = soup;
  CHECK(!validate(soup).ok());
  Mesh out;
  RepairReport rep;
  REQUIRE(repair(soup, out, RepairParams{}, &rep).ok());
  CHECK(validate(out).ok());
  CHECK(out.num_vertices() == m.num_vertices());
  CHECK(out.num_faces() == m.num_faces());
  CHECK(rep.dropped_degenerate == 1);
  CHECK(rep.dropped_duplicates == 1);
  CHECK(rep.flipped_faces > 0);
  CHECK(rep.welded_vertices == size_t(3 * m.num_faces() - m.num_vertices()));
  CHECK(rep.summary().find("welded") != std::string::npos);
  CHECK(soup.face_indices == before.face_indices);  // input unchanged
  CHECK(soup.positions == before.positions);
  // all faces now agree with the majority orientation of their component
  Adjacency adj;
  CHECK(build_adjacency(out, adj).ok());
}

TEST_CASE("repair: weld with tolerance, Moebius strip is refused") {
  Mesh m = flat_grid(2, 2);
  Mesh soup;
  for (Index f = 0; f < m.num_faces(); ++f) {
    Index c[3];
    for (int i = 0; i < 3; ++i) c[i] = soup.add_vertex(m.positions[m.face_vertex(f, i)] + Vec3(1e-7 * (f % 2), 0, 0));
    soup.add_face(c, 3);
  }
  Mesh out;
  RepairParams p;
  p.weld_tolerance = 1e-6;
  REQUIRE(repair(soup, out, p).ok());
  CHECK(out.num_vertices() == m.num_vertices());
  CHECK(validate(out).ok());
  // Moebius strip from quads
  Mesh mob;
  const int n = 12;
  const double pi = 3.14159265358979323846;
  for (int i = 0; i < n; ++i)
    for (int s = -1; s <= 1; s += 2) {
      const double t = 2 * pi * i / n, w = 0.3 * s;
      mob.add_vertex(Vec3((1 + w * std::cos(t / 2)) * std::cos(t), (1 + w * std::cos(t / 2)) * std::sin(t), w * std::sin(t / 2)));
    }
  for (int i = 0; i < n; ++i) {
    const Index a = 2 * i, b = 2 * i + 1;
    const Index c = i + 1 < n ? 2 * (i + 1) : 1, d = i + 1 < n ? 2 * (i + 1) + 1 : 0;  // the twist
    mob.add_face({a, c, d, b});
  }
  const Status st = repair(mob, out, RepairParams{});
  CHECK(st.code == Code::invalid_mesh);
  CHECK(st.message.find("orientable") != std::string::npos);
  // validation says so too (plan_path() and the CLI report validate()'s first problem),
  // on the Moebius strip's own orientation problem, and not on a separate orientable part
  Mesh both = mob;
  Mesh g = flat_grid(2, 1);
  std::reverse(g.face_indices.begin() + g.face_offsets[1], g.face_indices.begin() + g.face_offsets[2]);
  const Index base = both.num_vertices();
  for (Index v = 0; v < g.num_vertices(); ++v) both.add_vertex(g.positions[v] + Vec3(5, 0, 0));
  for (Index f = 0; f < g.num_faces(); ++f) {
    std::vector<Index> c;
    for (Index i = 0; i < g.face_size(f); ++i) c.push_back(base + g.face_vertex(f, i));
    both.add_face(c.data(), Index(c.size()));
  }
  const ValidationReport vr = validate(both);
  int moebius = 0, grid = 0;
  for (const MeshProblem& pr : vr.problems) {
    REQUIRE(pr.kind == ProblemKind::inconsistent_orientation);
    const bool said = pr.message.find("not orientable (Moebius-like)") != std::string::npos;
    if (pr.element < mob.num_faces()) moebius += said ? 1 : -100;
    else grid += said ? 1 : 0;
  }
  CHECK(moebius == 1);  // the strip has one twist: one edge run the same way
  CHECK(grid == 0);
  CHECK(validate(mob).status().message.find("not orientable") != std::string::npos);
}

TEST_CASE("repair: a non-manifold vertex gets a copy per extra fan") {
  // two square pyramids (open at their bases) touching tip to tip: the tip's faces form
  // two fans; plus a bow-tie of two triangles sharing one corner
  Mesh m;
  const Index tip = m.add_vertex(Vec3(0, 0, 0));
  for (double z : {1.0, -1.0}) {
    const Index b = m.num_vertices();
    const Vec3 square[4] = {Vec3(1, 0, z), Vec3(0, 1, z), Vec3(-1, 0, z), Vec3(0, -1, z)};
    for (const Vec3& c : square) m.add_vertex(c);
    for (int k = 0; k < 4; ++k) {
      const Index a = b + k, c = b + (k + 1) % 4;
      if (z > 0) m.add_face({tip, c, a}); else m.add_face({tip, a, c});
    }
  }
  const Index o = m.add_vertex(Vec3(5, 0, 0));
  const Index q1 = m.add_vertex(Vec3(6, 0, 0)), q2 = m.add_vertex(Vec3(6, 1, 0));
  const Index q3 = m.add_vertex(Vec3(4, 0, 0)), q4 = m.add_vertex(Vec3(4, -1, 0));
  m.add_face({o, q1, q2});
  m.add_face({o, q3, q4});
  const Mesh before = m;
  REQUIRE(!validate(m).ok());
  Mesh out;
  RepairReport rep;
  REQUIRE(repair(m, out, RepairParams{}, &rep).ok());
  CHECK(rep.non_manifold_vertices_split == 2);
  CHECK(out.num_vertices() == m.num_vertices() + 2);
  CHECK(out.num_faces() == m.num_faces());
  CHECK(validate(out).ok());
  CHECK(out.area() == doctest::Approx(m.area()));
  Adjacency adj;
  REQUIRE(build_adjacency(out, adj).ok());
  CHECK(compute_topology(out, adj).components == 4);
  CHECK(rep.summary().find("2 vertex copies") != std::string::npos);
  // the copies sit where the vertex was
  int at_tip = 0;
  for (const Vec3& p : out.positions) at_tip += p == Vec3(0, 0, 0);
  CHECK(at_tip == 2);
  CHECK(m.positions == before.positions);
  CHECK(m.face_indices == before.face_indices);
  // off: the mesh stays invalid
  RepairParams keep;
  keep.split_non_manifold_vertices = false;
  REQUIRE(repair(m, out, keep, &rep).ok());
  CHECK(rep.non_manifold_vertices_split == 0);
  CHECK(!validate(out).ok());
}

TEST_CASE("repair: non-manifold edge loses its extra faces") {
  Mesh m;
  m.add_vertex(Vec3(0, 0, 0)); m.add_vertex(Vec3(1, 0, 0)); m.add_vertex(Vec3(0, 1, 0));
  m.add_vertex(Vec3(0, -1, 0)); m.add_vertex(Vec3(0, 0, 1));
  m.add_face({0, 1, 2}); m.add_face({1, 0, 3}); m.add_face({0, 1, 4});
  Mesh out;
  RepairReport rep;
  REQUIRE(repair(m, out, RepairParams{}, &rep).ok());
  CHECK(rep.non_manifold_edges_split == 1);
  CHECK(validate(out).ok());
}

}  // TEST_SUITE
