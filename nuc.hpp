// nuc.hpp — non-revisiting uniform coverage (NUC) path planning on curved surfaces.
// https://example.invalid/nuc — MIT licence (see LICENSE). One header, C++17.
//
// A tool of radius r (spray gun, polishing pad, probe) must sweep a surface once,
// with few gaps and little overlap. nuc follows Yang et al., "Template-free
// Non-revisiting Uniform Coverage Path Planning on Curved Surfaces" (IEEE/ASME
// T-Mech 2023): remesh -> edge subdivision -> coverage skeleton -> optimise -> evaluate.
//
// USAGE (stb style). In exactly ONE .cpp file of your project:
//     #define NUC_IMPLEMENTATION
//     #include "nuc.hpp"
// and include "nuc.hpp" plainly everywhere else. Requires Eigen 3.4 and nanoflann
// (header-only). The C ABI (nuc_c.h) is compiled from nuc_c.cpp, which does the above.
//
//     nuc::Mesh mesh;
//     nuc::Status st = nuc::read_mesh("part.stl", mesh);
//     if (!st) { /* st.message names the problem */ }
//     nuc::SkeletonParams sp;                       // defaults: strategy paper
//     nuc::Path path;
//     st = nuc::coverage_skeleton(mesh, sp, path);  // visits every sub-facet once
//     for (const nuc::Waypoint& w : path.waypoints) use(w.position, w.normal);
//
// ERRORS. nuc's own code does not throw: every fallible call returns nuc::Status
// (code + message naming the problem). Allocation failure (std::bad_alloc) and
// nanoflann's internal exceptions may still propagate in C++; the C ABI catches all.
// Inputs are never modified. No output on stdout/stderr: logs go through callbacks.
//
// DETERMINISM. Same input + same seed -> bit-identical output. nuc uses its own PRNG
// (SplitMix64/xoshiro256**), never std:: distributions.
//
// CONFIGURATION (define before including, identically in every TU):
//   NUC_ASSERT(x)      assertion used for programmer errors (default: assert)
//   NUC_USER_CONFIG    "file.h" included first, may define the above
//   NUC_NO_THREADS     forwards NANOFLANN_NO_THREADS (nuc itself starts no threads)
//
// THREAD SAFETY. No mutable global state. Distinct objects may be used from distinct
// threads at once; one object must not be mutated from two threads at once.
//
// INDEX OF THIS FILE ([SECTION] markers, in data-flow order)
//   Config, version, includes
//   Status, logging, progress
//   Deterministic random numbers
//   Small geometry helpers
//   Mesh: indexed polygons, half-edge adjacency, topology
//   Validation and repair
//   Path: waypoints with normals, one segment per connected component
//   Edge subdivision (paper Eq. 1)
//   Coverage skeleton (paper Step 2, Eqs. 2-4, Theorems 1-2)
//   Surfaces: the one interface every downstream stage sees
//
#ifndef NUC_HPP_INCLUDED
#define NUC_HPP_INCLUDED

// ---- 10_core.hpp -----------------------------------------------------------
// [SECTION] Config, version, includes
#ifdef NUC_USER_CONFIG
#include NUC_USER_CONFIG
#endif
#ifndef NUC_ASSERT
#include <cassert>
#define NUC_ASSERT(x) assert(x)
#endif
#ifdef NUC_NO_THREADS
#ifndef NANOFLANN_NO_THREADS
#define NANOFLANN_NO_THREADS
#endif
#endif
#ifndef NANOFLANN_FIRST_MATCH
#define NANOFLANN_FIRST_MATCH  // stable tie-breaking in kd-tree queries (determinism)
#endif

#define NUC_VERSION_MAJOR 0
#define NUC_VERSION_MINOR 1
#define NUC_VERSION_PATCH 0
#define NUC_VERSION_NUMBER (NUC_VERSION_MAJOR * 10000 + NUC_VERSION_MINOR * 100 + NUC_VERSION_PATCH)
#define NUC_VERSION_STRING "0.1.0"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace nuc {

// [SECTION] Status, logging, progress
using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Index = int32_t;               // vertex / face / waypoint index; -1 = none
constexpr Index kNone = -1;

/// Error codes. Values are part of the C ABI (nuc_status) and never renumbered.
enum class Code : int {
  ok = 0,
  invalid_argument = 1,   // a parameter out of range (r <= 0, NaN, ...)
  invalid_mesh = 2,       // the mesh violates a documented requirement
  io_error = 3,           // a file could not be opened / read / written
  parse_error = 4,        // a file's content is malformed
  unsupported = 5,        // a valid request nuc cannot serve (e.g. fit a closed mesh)
  cancelled = 6,          // a progress callback asked to stop
  buffer_too_small = 7,   // C ABI only
  out_of_memory = 8,
  internal = 9,           // a bug: please report
  budget_exceeded = 10,   // the result would exceed a documented size budget
};

const char* code_name(Code c) noexcept;

/// Result of every fallible call: a code and a message naming the problem.
struct Status {
  Code code = Code::ok;
  std::string message;
  Status() = default;
  Status(Code c, std::string msg) : code(c), message(std::move(msg)) {}
  static Status Ok() { return Status(); }
  bool ok() const noexcept { return code == Code::ok; }
  explicit operator bool() const noexcept { return ok(); }
};

inline Status error(Code c, std::string msg) { return Status(c, std::move(msg)); }

/// Log sink: level 0 = debug, 1 = info, 2 = warning.
using LogFn = std::function<void(int level, const std::string& msg)>;
/// Progress sink: stage name, fraction in [0,1]. Return false to cancel.
using ProgressFn = std::function<bool(const char* stage, double fraction)>;

// [SECTION] Deterministic random numbers
/// xoshiro256** seeded through SplitMix64. The same seed gives the same stream on
/// every platform and standard library (std:: distributions do not).
class Rng {
 public:
  explicit Rng(uint64_t seed = 0x6e7563ULL) { reseed(seed); }
  void reseed(uint64_t seed) {
    for (auto& s : s_) {
      seed += 0x9e3779b97f4a7c15ULL;
      uint64_t z = seed;
      z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
      z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
      s = z ^ (z >> 31);
    }
  }
  uint64_t next() {
    const uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0]; s_[3] ^= s_[1]; s_[1] ^= s_[2]; s_[0] ^= s_[3];
    s_[2] ^= t; s_[3] = rotl(s_[3], 45);
    return result;
  }
  /// Uniform in [0, 1) with 53 random bits.
  double uniform() { return double(next() >> 11) * (1.0 / 9007199254740992.0); }
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  /// Uniform integer in [0, n), n > 0 (bias below 2^-11 for n < 2^42; portable, no __int128).
  uint64_t below(uint64_t n) {
    const uint64_t k = uint64_t(uniform() * double(n));
    return k < n ? k : n - 1;
  }
 private:
  static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  uint64_t s_[4];
};

// [SECTION] Small geometry helpers
inline bool finite3(const Vec3& v) { return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z()); }

/// Closest point to p on triangle (a,b,c) (Ericson, Real-Time Collision Detection 5.1.5).
/// Also returns barycentric coordinates (wa, wb, wc) of the foot point.
Vec3 closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c,
                               Vec3* bary = nullptr);

/// Axis-aligned bounding-box tree over triangles for closest-point queries.
/// Build O(n log n), query O(log n) typical. Immutable after build: concurrent
/// queries from several threads are safe.
class TriangleTree {
 public:
  TriangleTree() = default;
  /// tri[i] holds the three corner indices of triangle i into pts.
  void build(const std::vector<Vec3>& pts, const std::vector<std::array<Index, 3>>& tris);
  bool empty() const { return tris_.empty(); }
  struct Hit {
    Vec3 point = Vec3::Zero();
    Vec3 bary = Vec3::Zero();  // barycentric coordinates in triangle `tri`
    Index tri = kNone;
    double dist2 = std::numeric_limits<double>::infinity();
  };
  /// Closest point on the triangle set to q. Only triangles closer than
  /// sqrt(max_dist2) are considered; hit.tri == kNone if none is.
  Hit closest(const Vec3& q, double max_dist2 = std::numeric_limits<double>::infinity()) const;
  const std::vector<Vec3>& points() const { return pts_; }
  const std::vector<std::array<Index, 3>>& triangles() const { return tris_; }
 private:
  struct Node { Eigen::AlignedBox3d box; Index left = kNone, right = kNone, first = 0, count = 0; };
  std::vector<Vec3> pts_;
  std::vector<std::array<Index, 3>> tris_;
  std::vector<Index> order_;
  std::vector<Node> nodes_;
};

}  // namespace nuc

// ---- 20_mesh.hpp -----------------------------------------------------------
namespace nuc {

// [SECTION] Mesh: indexed polygons, half-edge adjacency, topology
/// An indexed polygon mesh (triangles, quads, n-gons) in compressed rows:
/// face f has corners face_indices[face_offsets[f] .. face_offsets[f+1]).
/// Half-edge h = face_offsets[f] + i runs from corner i to corner i+1 of face f.
struct Mesh {
  std::vector<Vec3> positions;
  std::vector<Index> face_offsets{0};
  std::vector<Index> face_indices;

  Index num_vertices() const { return Index(positions.size()); }
  Index num_faces() const { return Index(face_offsets.size()) - 1; }
  Index num_halfedges() const { return Index(face_indices.size()); }
  Index face_size(Index f) const { return face_offsets[f + 1] - face_offsets[f]; }
  Index face_vertex(Index f, Index i) const { return face_indices[face_offsets[f] + i]; }
  const Index* face_begin(Index f) const { return face_indices.data() + face_offsets[f]; }
  bool empty() const { return num_faces() <= 0; }
  void clear() { positions.clear(); face_offsets.assign(1, 0); face_indices.clear(); }

  Index add_vertex(const Vec3& p) { positions.push_back(p); return Index(positions.size()) - 1; }
  /// Appends a face; indices are not checked here (validate() does).
  Index add_face(const Index* idx, Index n) {
    face_indices.insert(face_indices.end(), idx, idx + n);
    face_offsets.push_back(Index(face_indices.size()));
    return num_faces() - 1;
  }
  Index add_face(std::initializer_list<Index> idx) { return add_face(idx.begin(), Index(idx.size())); }

  /// Builds a mesh from flat arrays: xyz (3 per vertex) and either a fixed face size
  /// (face_sizes == nullptr, all faces have `fixed_size` corners) or per-face sizes.
  static Mesh from_arrays(const double* xyz, size_t num_vertices, const Index* indices,
                          size_t num_faces, const Index* face_sizes, Index fixed_size = 3);

  /// Barycentre of face f (mean of its corners).
  Vec3 face_centroid(Index f) const;
  /// Area vector of face f (Newell's method: |v| = area, v/|v| = unit normal; valid
  /// for non-planar polygons too).
  Vec3 face_area_vector(Index f) const;
  /// Total area (sum of |face_area_vector|).
  double area() const;
  Eigen::AlignedBox3d bounds() const;
  /// Fan triangulation of every face (corner 0 as apex); tri_face[i] = source face.
  void triangulate(std::vector<std::array<Index, 3>>& tris, std::vector<Index>* tri_face = nullptr) const;
};

/// Edge adjacency over half-edges. Built in linear time (vertex-bucketed, no sort).
struct Adjacency {
  std::vector<Index> opposite;   ///< per half-edge: the twin half-edge, or kNone on a boundary
  std::vector<Index> face_of;    ///< per half-edge: its face
  Index next(const Mesh& m, Index h) const {
    const Index f = face_of[h];
    return h + 1 < m.face_offsets[f + 1] ? h + 1 : m.face_offsets[f];
  }
  Index prev(const Mesh& m, Index h) const {
    const Index f = face_of[h];
    return h > m.face_offsets[f] ? h - 1 : m.face_offsets[f + 1] - 1;
  }
  Index source(const Mesh& m, Index h) const { return m.face_indices[h]; }
  Index target(const Mesh& m, Index h) const { return m.face_indices[next(m, h)]; }
  bool is_boundary(Index h) const { return opposite[h] == kNone; }
};

/// Builds the adjacency. Fails (Code::invalid_mesh, naming the edge and faces) on an
/// edge shared by more than two faces or by two faces with the same direction
/// (inconsistent orientation). Indices must be valid (see validate()).
Status build_adjacency(const Mesh& m, Adjacency& adj);

/// Topological summary. Genus is summed over components (each closed or bounded
/// orientable component: chi = 2 - 2g - b).
struct Topology {
  Index vertices = 0, faces = 0, edges = 0;
  Index components = 0;
  Index boundary_loops = 0;
  Index isolated_vertices = 0;       ///< vertices referenced by no face (ignored below)
  int euler_characteristic = 0;      ///< V - E + F over referenced vertices
  int genus = 0;
  std::vector<Index> face_component; ///< per face: its component id (0..components-1)
  std::vector<std::vector<Index>> boundary_loop_halfedges; ///< each loop as boundary half-edges
};
/// Requires a valid adjacency (see build_adjacency()).
Topology compute_topology(const Mesh& m, const Adjacency& adj);

// [SECTION] Validation and repair
enum class ProblemKind : int {
  empty_mesh, bad_index, non_finite_coordinate, degenerate_face, duplicate_face,
  non_manifold_edge, non_manifold_vertex, inconsistent_orientation, too_large
};
const char* problem_kind_name(ProblemKind k) noexcept;

struct MeshProblem {
  ProblemKind kind;
  Index element;      ///< face or vertex index the problem is about (kind decides which)
  std::string message;
};

struct ValidationReport {
  std::vector<MeshProblem> problems;  ///< at most ValidateParams::max_problems
  size_t total = 0;                   ///< all problems found, even those not listed
  bool ok() const { return total == 0; }
  /// "invalid mesh: face 12: index 40 out of range [0, 30) (and 3 more problems)"
  Status status() const;
};

struct ValidateParams {
  size_t max_problems = 100;
  Index max_face_size = 1 << 16;   ///< larger faces are reported as too_large
};

/// Checks everything downstream stages rely on. Never modifies the mesh.
ValidationReport validate(const Mesh& m, const ValidateParams& params = {});

struct RepairParams {
  double weld_tolerance = 0;     ///< absolute distance; 0 = weld exactly coincident vertices only
  bool weld = true;
  bool drop_degenerate = true;   ///< faces with < 3 distinct vertices or zero area
  bool drop_duplicates = true;
  bool orient = true;            ///< flip faces to a consistent orientation per component
  bool drop_unreferenced = true;
  bool drop_non_finite = true;   ///< drop faces touching NaN/Inf vertices
};
struct RepairReport {
  size_t welded_vertices = 0, dropped_degenerate = 0, dropped_duplicates = 0, dropped_bad_index = 0;
  size_t flipped_faces = 0, dropped_unreferenced = 0, dropped_non_finite = 0;
  size_t non_manifold_edges_split = 0;   ///< faces removed to make edges manifold
  std::string summary() const;
};
/// Returns a repaired copy in `out` (the input is not modified). Non-orientable
/// components cannot be oriented: Code::invalid_mesh names them.
Status repair(const Mesh& in, Mesh& out, const RepairParams& params, RepairReport* report = nullptr);

}  // namespace nuc

// ---- 40_path.hpp -----------------------------------------------------------
namespace nuc {

// [SECTION] Path: waypoints with normals, one segment per connected component
struct Waypoint {
  Vec3 position = Vec3::Zero();
  Vec3 normal = Vec3::UnitZ();   ///< unit surface normal (tool axis points along it)
  Index facet = kNone;           ///< source facet of the remeshed mesh, if from a skeleton
  Index corner = kNone;          ///< sub-facet corner within that facet (0..n-1)
};

/// A coverage path. Segment s spans waypoints [segment_offsets[s], segment_offsets[s+1]);
/// a surface with several connected components gives one segment each.
struct Path {
  std::vector<Waypoint> waypoints;
  std::vector<Index> segment_offsets{0};
  Index num_segments() const { return Index(segment_offsets.size()) - 1; }
  Index size() const { return Index(waypoints.size()); }
  void clear() { waypoints.clear(); segment_offsets.assign(1, 0); }
  /// Closes the current segment (no-op if it is empty).
  void end_segment() {
    if (Index(waypoints.size()) > segment_offsets.back()) segment_offsets.push_back(Index(waypoints.size()));
  }
  /// Polyline length summed over segments (no jumps between segments).
  double length() const;
};

/// Path CSV: a header line "x,y,z,nx,ny,nz" then one waypoint per line. A line
/// "# segment" starts a new segment. The reader also takes 3 columns (x,y,z: normals
/// are then left as (0,0,0), meaning "take the surface's"), ignores other '#' lines
/// and blank lines, and names the line of any malformed entry.
Status write_path_csv(const std::string& file, const Path& path);
Status read_path_csv(const std::string& file, Path& path);
/// In-memory variants (used by the file versions and by tests/fuzzers).
std::string path_to_csv(const Path& path);
Status path_from_csv(const std::string& text, Path& path, const std::string& name = "<memory>");

}  // namespace nuc
// ---- 45_skeleton.hpp -------------------------------------------------------
namespace nuc {

class Surface;  // 50_surface.hpp

// [SECTION] Edge subdivision (paper Eq. 1)
/// Splits every n-gon F = (v_0..v_{n-1}) into n quads q_k = [b, m_k, v_{k+1}, m_{k+1}],
/// b the barycentre, m_k the midpoint of edge (v_k, v_{k+1}). Quad q_k of face f is
/// face number `mesh.face_offsets[f] + k` of the result (one quad per half-edge), so
/// sub-facet ids are half-edge ids. Output vertices: the input vertices, then one
/// midpoint per undirected edge, then one barycentre per face. Orientation follows the
/// input. Requires a valid mesh (validate()).
Status subdivide(const Mesh& mesh, Mesh& quads);

/// Centre of sub-facet k of face f (the mean of its four corners), written as a
/// combination of the face's vertices: b/4 + v_k/8 + v_{k+1}/2 + v_{k+2}/8.
Vec3 subfacet_center(const Mesh& mesh, Index f, Index k);

/// Area-weighted vertex normals (sum of incident face area vectors, normalised),
/// consistent with the face winding. Isolated vertices get +z.
std::vector<Vec3> vertex_normals(const Mesh& mesh);

// [SECTION] Coverage skeleton (paper Step 2, Eqs. 2-4, Theorems 1-2)
/// How the spanning tree of facets is grown; the walk around it is the path.
enum class SkeletonStrategy : int {
  paper = 0,          ///< depth-first, first uncovered neighbour in edge order (the paper's rule)
  breadth_first = 1,  ///< breadth-first from the start facet: shorter branches, more turns
};
const char* strategy_name(SkeletonStrategy s) noexcept;
/// Parses "paper", "bfs" / "breadth-first"; false if unknown.
bool parse_strategy(const std::string& name, SkeletonStrategy& out);

struct SkeletonParams {
  SkeletonStrategy strategy = SkeletonStrategy::paper;
  /// Facet holding the first (and last) sub-facet of the first component's segment;
  /// kNone = chosen by Theorem 1 (a boundary facet on open surfaces).
  Index start_facet = kNone;
  /// Optional surface to project waypoints onto (position and normal); nullptr = use
  /// the mesh itself (vertex normals interpolated at the sub-facet centre).
  const Surface* surface = nullptr;
};

/// Per-component summary of a skeleton.
struct SkeletonInfo {
  Index facets = 0, subfacets = 0, components = 0;
  std::vector<Index> start_facets;  ///< the root facet of each component's tree
};

/// A path through every sub-facet of `mesh` exactly once, each step to an edge-adjacent
/// sub-facet; one Path segment per connected component. Linear time and memory.
/// Waypoints carry (facet, corner) = (f, k) of sub-facet q_k of face f.
/// Errors: Code::invalid_mesh (validation problems, named), Code::invalid_argument
/// (start_facet out of range).
Status coverage_skeleton(const Mesh& mesh, const SkeletonParams& params, Path& path, SkeletonInfo* info = nullptr);

}  // namespace nuc
// ---- 50_surface.hpp --------------------------------------------------------
namespace nuc {

// [SECTION] Surfaces: the one interface every downstream stage sees
/// A point on a surface with its unit normal; uv is set on charted surfaces and
/// face on mesh surfaces.
struct SurfacePoint {
  Vec3 position = Vec3::Zero();
  Vec3 normal = Vec3::UnitZ();
  Vec2 uv = Vec2(std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN());
  Index face = kNone;
};

/// Analytic surfaces, fitted B-splines and meshes all implement this. Implementations
/// are immutable after construction, so const calls may run from several threads.
class Surface {
 public:
  virtual ~Surface() = default;
  virtual std::string name() const = 0;
  /// Foot point of q on the surface (its closest point) with the unit normal there.
  virtual SurfacePoint closest_point(const Vec3& q) const = 0;
  /// n area-uniform random points, the same for the same seed on every platform.
  virtual void sample(size_t n, uint64_t seed, std::vector<SurfacePoint>& out) const = 0;
  virtual double area() const = 0;
  virtual Eigen::AlignedBox3d bounds() const = 0;
  /// A triangle mesh of the surface with edges of about `edge_length` (mesh units).
  virtual Status tessellate(double edge_length, Mesh& out) const = 0;

  // Optional (u, v) chart: the trimmed parameter domain of a parametric surface.
  virtual bool has_chart() const { return false; }
  /// True if uv lies in the (trimmed) domain.
  virtual bool chart_contains(const Vec2& uv) const { (void)uv; return false; }
  /// Point, first derivatives and unit normal at uv (uv inside the domain).
  virtual SurfacePoint eval(const Vec2& uv, Vec3* du = nullptr, Vec3* dv = nullptr) const {
    (void)uv; (void)du; (void)dv; return SurfacePoint{};
  }
};

}  // namespace nuc

#endif // NUC_HPP_INCLUDED

#if defined(NUC_IMPLEMENTATION) && !defined(NUC_IMPLEMENTATION_DONE)
#define NUC_IMPLEMENTATION_DONE

// ---- 10_core.hpp (implementation) ------------------------------------------
namespace nuc {

const char* code_name(Code c) noexcept {
  switch (c) {
    case Code::ok: return "ok";
    case Code::invalid_argument: return "invalid argument";
    case Code::invalid_mesh: return "invalid mesh";
    case Code::io_error: return "I/O error";
    case Code::parse_error: return "parse error";
    case Code::unsupported: return "unsupported";
    case Code::cancelled: return "cancelled";
    case Code::buffer_too_small: return "buffer too small";
    case Code::out_of_memory: return "out of memory";
    case Code::internal: return "internal error";
    case Code::budget_exceeded: return "budget exceeded";
  }
  return "unknown";
}

Vec3 closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c, Vec3* bary) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  auto out = [&](double u, double v, double w) {
    if (bary) *bary = Vec3(u, v, w);
    return Vec3(u * a + v * b + w * c);
  };
  if (d1 <= 0 && d2 <= 0) return out(1, 0, 0);
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return out(0, 1, 0);
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return out(1 - v, v, 0);
  }
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return out(0, 0, 1);
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return out(1 - w, 0, w);
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return out(0, 1 - w, w);
  }
  const double sum = va + vb + vc;
  if (!(std::abs(sum) > 0)) return out(1, 0, 0);  // degenerate triangle
  const double denom = 1.0 / sum;
  const double v = vb * denom, w = vc * denom;
  return out(1 - v - w, v, w);
}

void TriangleTree::build(const std::vector<Vec3>& pts, const std::vector<std::array<Index, 3>>& tris) {
  pts_ = pts;
  tris_ = tris;
  nodes_.clear();
  const Index n = Index(tris_.size());
  order_.resize(n);
  for (Index i = 0; i < n; ++i) order_[i] = i;
  if (n == 0) return;
  std::vector<Vec3> centroid(n);
  std::vector<Eigen::AlignedBox3d> tbox(n);
  for (Index i = 0; i < n; ++i) {
    const auto& t = tris_[i];
    centroid[i] = (pts_[t[0]] + pts_[t[1]] + pts_[t[2]]) / 3.0;
    tbox[i].setEmpty();
    for (int k = 0; k < 3; ++k) tbox[i].extend(pts_[t[k]]);
  }
  nodes_.reserve(2 * size_t(n));
  nodes_.push_back(Node{});
  nodes_[0].first = 0; nodes_[0].count = n;
  // explicit stack: no recursion depth issues on large meshes
  std::vector<Index> stack{0};
  while (!stack.empty()) {
    const Index ni = stack.back(); stack.pop_back();
    Node node = nodes_[ni];
    node.box.setEmpty();
    Eigen::AlignedBox3d cbox; cbox.setEmpty();
    for (Index k = node.first; k < node.first + node.count; ++k) {
      node.box.extend(tbox[order_[k]]);
      cbox.extend(centroid[order_[k]]);
    }
    if (node.count > 4) {
      int axis; (cbox.max() - cbox.min()).maxCoeff(&axis);
      const Index mid = node.first + node.count / 2;
      std::nth_element(order_.begin() + node.first, order_.begin() + mid, order_.begin() + node.first + node.count,
                       [&](Index a, Index b) {
                         const double ca = centroid[a][axis], cb = centroid[b][axis];
                         return ca < cb || (ca == cb && a < b);
                       });
      Node l, r;
      l.first = node.first; l.count = mid - node.first;
      r.first = mid; r.count = node.first + node.count - mid;
      node.left = Index(nodes_.size()); nodes_.push_back(l);
      node.right = Index(nodes_.size()); nodes_.push_back(r);
      stack.push_back(node.right); stack.push_back(node.left);
    }
    nodes_[ni] = node;
  }
}

TriangleTree::Hit TriangleTree::closest(const Vec3& q, double max_dist2) const {
  Hit best;
  best.dist2 = max_dist2;
  if (nodes_.empty()) return best;
  Index stack[128]; int sp = 0;
  stack[sp++] = 0;
  while (sp > 0) {
    const Node& nd = nodes_[stack[--sp]];
    if (nd.box.squaredExteriorDistance(q) >= best.dist2) continue;
    if (nd.left == kNone) {
      for (Index k = nd.first; k < nd.first + nd.count; ++k) {
        const Index t = order_[k];
        Vec3 bc;
        const Vec3 p = closest_point_on_triangle(q, pts_[tris_[t][0]], pts_[tris_[t][1]], pts_[tris_[t][2]], &bc);
        const double d2 = (p - q).squaredNorm();
        if (d2 < best.dist2 || (d2 == best.dist2 && best.tri != kNone && t < best.tri)) {
          best.dist2 = d2; best.point = p; best.bary = bc; best.tri = t;
        }
      }
    } else {
      const double dl = nodes_[nd.left].box.squaredExteriorDistance(q);
      const double dr = nodes_[nd.right].box.squaredExteriorDistance(q);
      // push the farther child first so the nearer is searched first
      if (sp + 2 > 128) continue;  // cannot happen: depth <= log2(n)+1 for median splits
      if (dl <= dr) { stack[sp++] = nd.right; stack[sp++] = nd.left; }
      else { stack[sp++] = nd.left; stack[sp++] = nd.right; }
    }
  }
  if (best.tri == kNone) best.dist2 = std::numeric_limits<double>::infinity();
  return best;
}

}  // namespace nuc
// ---- 20_mesh.hpp (implementation) ------------------------------------------
namespace nuc {

Mesh Mesh::from_arrays(const double* xyz, size_t nv, const Index* indices, size_t nf, const Index* face_sizes,
                       Index fixed_size) {
  Mesh m;
  m.positions.resize(nv);
  for (size_t i = 0; i < nv; ++i) m.positions[i] = Vec3(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
  m.face_offsets.resize(nf + 1);
  m.face_offsets[0] = 0;
  size_t total = 0;
  for (size_t f = 0; f < nf; ++f) {
    total += size_t(face_sizes ? face_sizes[f] : fixed_size);
    m.face_offsets[f + 1] = Index(total);
  }
  m.face_indices.assign(indices, indices + total);
  return m;
}

Vec3 Mesh::face_centroid(Index f) const {
  Vec3 c = Vec3::Zero();
  const Index n = face_size(f);
  for (Index i = 0; i < n; ++i) c += positions[face_vertex(f, i)];
  return c / double(n);
}

Vec3 Mesh::face_area_vector(Index f) const {
  // Newell: 0.5 * sum (v_i x v_{i+1}), taken about the centroid for accuracy far from the origin.
  const Vec3 c = face_centroid(f);
  const Index n = face_size(f);
  Vec3 a = Vec3::Zero();
  for (Index i = 0; i < n; ++i)
    a += (positions[face_vertex(f, i)] - c).cross(positions[face_vertex(f, (i + 1) % n)] - c);
  return 0.5 * a;
}

double Mesh::area() const {
  double s = 0;
  for (Index f = 0; f < num_faces(); ++f) s += face_area_vector(f).norm();
  return s;
}

Eigen::AlignedBox3d Mesh::bounds() const {
  Eigen::AlignedBox3d b; b.setEmpty();
  for (const Vec3& p : positions) b.extend(p);
  return b;
}

void Mesh::triangulate(std::vector<std::array<Index, 3>>& tris, std::vector<Index>* tri_face) const {
  tris.clear();
  if (tri_face) tri_face->clear();
  for (Index f = 0; f < num_faces(); ++f) {
    const Index n = face_size(f);
    for (Index i = 1; i + 1 < n; ++i) {
      tris.push_back({face_vertex(f, 0), face_vertex(f, i), face_vertex(f, i + 1)});
      if (tri_face) tri_face->push_back(f);
    }
  }
}

namespace detail {
// Outgoing half-edges bucketed by source vertex (compressed rows): linear-time lookups
// of "the half-edge a->b" without hashing or sorting.
struct VertexStar {
  std::vector<Index> start, he;
  void build(const Mesh& m) {
    const Index nv = m.num_vertices();
    start.assign(size_t(nv) + 1, 0);
    for (Index v : m.face_indices) ++start[size_t(v) + 1];
    for (Index v = 0; v < nv; ++v) start[v + 1] += start[v];
    he.resize(m.face_indices.size());
    std::vector<Index> fill(start.begin(), start.end() - 1);
    for (Index h = 0; h < Index(m.face_indices.size()); ++h) he[fill[m.face_indices[h]]++] = h;
  }
};
inline std::vector<Index> face_of_halfedges(const Mesh& m) {
  std::vector<Index> face_of(m.face_indices.size());
  for (Index f = 0; f < m.num_faces(); ++f)
    for (Index h = m.face_offsets[f]; h < m.face_offsets[f + 1]; ++h) face_of[h] = f;
  return face_of;
}
}  // namespace detail

Status build_adjacency(const Mesh& m, Adjacency& adj) {
  adj.face_of = detail::face_of_halfedges(m);
  adj.opposite.assign(m.face_indices.size(), kNone);
  detail::VertexStar star;
  star.build(m);
  const Index nh = m.num_halfedges();
  for (Index h = 0; h < nh; ++h) {
    if (adj.opposite[h] != kNone) continue;
    const Index a = m.face_indices[h], b = adj.target(m, h);
    Index twin = kNone, same = 0, twins = 0;
    for (Index k = star.start[b]; k < star.start[b + 1]; ++k) {
      const Index g = star.he[k];
      if (adj.target(m, g) == a) { ++twins; twin = g; }
    }
    for (Index k = star.start[a]; k < star.start[a + 1]; ++k) {
      const Index g = star.he[k];
      if (g != h && adj.target(m, g) == b) ++same;
    }
    if (twins + same + 1 > 2)
      return error(Code::invalid_mesh, "non-manifold edge (" + std::to_string(a) + ", " + std::to_string(b) +
                                           ") is shared by " + std::to_string(twins + same + 1) + " faces (face " +
                                           std::to_string(adj.face_of[h]) + " among them)");
    if (same > 0)
      return error(Code::invalid_mesh, "inconsistent orientation: faces sharing edge (" + std::to_string(a) + ", " +
                                           std::to_string(b) + ") traverse it in the same direction (face " +
                                           std::to_string(adj.face_of[h]) + ")");
    if (twins == 1) { adj.opposite[h] = twin; adj.opposite[twin] = h; }
  }
  return Status::Ok();
}

Topology compute_topology(const Mesh& m, const Adjacency& adj) {
  Topology t;
  t.faces = m.num_faces();
  t.vertices = m.num_vertices();
  std::vector<char> used(size_t(m.num_vertices()), 0);
  for (Index v : m.face_indices) used[v] = 1;
  Index referenced = 0;
  for (char u : used) referenced += u;
  t.isolated_vertices = t.vertices - referenced;
  // components: breadth-first over faces through twins
  t.face_component.assign(size_t(t.faces), kNone);
  std::vector<Index> queue;
  for (Index f0 = 0; f0 < t.faces; ++f0) {
    if (t.face_component[f0] != kNone) continue;
    const Index c = t.components++;
    t.face_component[f0] = c;
    queue.assign(1, f0);
    for (size_t qi = 0; qi < queue.size(); ++qi) {
      const Index f = queue[qi];
      for (Index h = m.face_offsets[f]; h < m.face_offsets[f + 1]; ++h) {
        const Index o = adj.opposite[h];
        if (o == kNone) continue;
        const Index g = adj.face_of[o];
        if (t.face_component[g] == kNone) { t.face_component[g] = c; queue.push_back(g); }
      }
    }
  }
  // per component V, E, F, boundary loops
  std::vector<long long> V(size_t(t.components), 0), E(size_t(t.components), 0), F(size_t(t.components), 0),
      B(size_t(t.components), 0);
  for (Index f = 0; f < t.faces; ++f) ++F[t.face_component[f]];
  std::vector<Index> vcomp(size_t(m.num_vertices()), kNone);
  for (Index h = 0; h < m.num_halfedges(); ++h) {
    const Index c = t.face_component[adj.face_of[h]];
    const Index v = m.face_indices[h];
    if (vcomp[v] == kNone) { vcomp[v] = c; ++V[c]; }
    if (adj.opposite[h] == kNone || adj.opposite[h] > h) ++E[c];
  }
  std::vector<char> seen(m.face_indices.size(), 0);
  for (Index h0 = 0; h0 < m.num_halfedges(); ++h0) {
    if (adj.opposite[h0] != kNone || seen[h0]) continue;
    std::vector<Index> loop;
    Index h = h0;
    // walk along the boundary: from h (a->b) find the boundary half-edge leaving b
    for (Index guard = 0; guard <= m.num_halfedges(); ++guard) {
      seen[h] = 1;
      loop.push_back(h);
      Index g = adj.next(m, h);
      for (Index spin = 0; adj.opposite[g] != kNone && spin <= m.num_halfedges(); ++spin) g = adj.next(m, adj.opposite[g]);
      if (adj.opposite[g] != kNone || g == h0 || seen[g]) break;
      h = g;
    }
    ++B[t.face_component[adj.face_of[h0]]];
    t.boundary_loop_halfedges.push_back(std::move(loop));
  }
  t.boundary_loops = Index(t.boundary_loop_halfedges.size());
  long long chi_total = 0;
  for (Index c = 0; c < t.components; ++c) {
    t.edges += Index(E[c]);
    const long long chi = V[c] - E[c] + F[c];
    chi_total += chi;
    t.genus += int((2 - chi - B[c]) / 2);
  }
  t.euler_characteristic = int(chi_total);
  return t;
}

const char* problem_kind_name(ProblemKind k) noexcept {
  switch (k) {
    case ProblemKind::empty_mesh: return "empty mesh";
    case ProblemKind::bad_index: return "bad index";
    case ProblemKind::non_finite_coordinate: return "non-finite coordinate";
    case ProblemKind::degenerate_face: return "degenerate face";
    case ProblemKind::duplicate_face: return "duplicate face";
    case ProblemKind::non_manifold_edge: return "non-manifold edge";
    case ProblemKind::non_manifold_vertex: return "non-manifold vertex";
    case ProblemKind::inconsistent_orientation: return "inconsistent orientation";
    case ProblemKind::too_large: return "too large";
  }
  return "unknown";
}

Status ValidationReport::status() const {
  if (ok()) return Status::Ok();
  std::string msg = problems.empty() ? std::string("invalid mesh") : problems.front().message;
  if (total > 1) msg += " (and " + std::to_string(total - 1) + " more problem" + (total > 2 ? "s" : "") + ")";
  return error(Code::invalid_mesh, msg);
}

namespace detail {
// Sorted copy of face f's corners in buf (stack storage for faces up to 16 corners).
struct SortedCorners {
  std::array<Index, 16> small;
  std::vector<Index> large;
  const Index* b = nullptr;
  const Index* e = nullptr;
  SortedCorners(const Mesh& m, Index f) {
    const Index n = m.face_size(f);
    Index* d;
    if (n <= 16) d = small.data();
    else { large.resize(size_t(n)); d = large.data(); }
    std::copy(m.face_begin(f), m.face_begin(f) + n, d);
    std::sort(d, d + n);
    b = d; e = d + n;
  }
  bool operator==(const SortedCorners& o) const { return (e - b) == (o.e - o.b) && std::equal(b, e, o.b); }
};

// validate() and the stages that need its adjacency share this: when the mesh is valid
// and adj_out is given, the adjacency it built is handed back (no second pass).
inline ValidationReport validate_impl(const Mesh& m, const ValidateParams& params, Adjacency* adj_out) {
  ValidationReport r;
  auto add = [&](ProblemKind k, Index e, std::string msg) {
    ++r.total;
    if (r.problems.size() < params.max_problems) r.problems.push_back({k, e, std::move(msg)});
  };
  const Index nv = m.num_vertices();
  // structural sanity of the compressed rows first: everything below indexes through them
  bool rows_ok = !m.face_offsets.empty() && m.face_offsets[0] == 0 &&
                 size_t(m.face_offsets.back()) == m.face_indices.size();
  for (size_t f = 0; rows_ok && f + 1 < m.face_offsets.size(); ++f)
    if (m.face_offsets[f + 1] < m.face_offsets[f]) rows_ok = false;
  if (!rows_ok) {
    add(ProblemKind::bad_index, kNone, "face offsets are not a non-decreasing sequence from 0 to the index count");
    return r;
  }
  if (m.num_faces() == 0 || nv == 0) {
    add(ProblemKind::empty_mesh, kNone, "empty mesh: " + std::to_string(nv) + " vertices, " +
                                            std::to_string(m.num_faces()) + " faces");
    return r;
  }
  for (Index v = 0; v < nv; ++v)
    if (!finite3(m.positions[v])) add(ProblemKind::non_finite_coordinate, v, "vertex " + std::to_string(v) + " has a non-finite coordinate");
  bool indices_ok = true;
  for (Index f = 0; f < m.num_faces(); ++f) {
    const Index n = m.face_size(f);
    if (n > params.max_face_size) {
      add(ProblemKind::too_large, f, "face " + std::to_string(f) + " has " + std::to_string(n) + " corners (limit " +
                                         std::to_string(params.max_face_size) + ")");
      indices_ok = false;
      continue;
    }
    bool bad = false;
    for (Index i = 0; i < n; ++i) {
      const Index v = m.face_vertex(f, i);
      if (v < 0 || v >= nv) {
        add(ProblemKind::bad_index, f, "face " + std::to_string(f) + ": vertex index " + std::to_string(v) +
                                           " out of range [0, " + std::to_string(nv) + ")");
        bad = true;
      }
    }
    if (bad) { indices_ok = false; continue; }
    if (n < 3) {
      add(ProblemKind::degenerate_face, f, "face " + std::to_string(f) + " has " + std::to_string(n) + " corners (needs 3 or more)");
      indices_ok = false;
      continue;
    }
    const SortedCorners c(m, f);
    const Index* rep = std::adjacent_find(c.b, c.e);
    if (rep != c.e) {
      add(ProblemKind::degenerate_face, f, "face " + std::to_string(f) + " repeats vertex " + std::to_string(*rep));
      indices_ok = false;
      continue;
    }
    const Vec3 a = m.face_area_vector(f);
    if (finite3(a) && a.squaredNorm() == 0.0)
      add(ProblemKind::degenerate_face, f, "face " + std::to_string(f) + " has zero area (collinear corners)");
  }
  if (!indices_ok) return r;  // adjacency needs valid rows
  // Duplicate faces (same vertex set, any order or orientation): bucket faces by their
  // smallest vertex (counting sort, linear) and compare within buckets only.
  {
    std::vector<Index> start(size_t(nv) + 1, 0), minv(size_t(m.num_faces()));
    for (Index f = 0; f < m.num_faces(); ++f) {
      minv[f] = *std::min_element(m.face_begin(f), m.face_begin(f) + m.face_size(f));
      ++start[size_t(minv[f]) + 1];
    }
    for (Index v = 0; v < nv; ++v) start[v + 1] += start[v];
    std::vector<Index> bucket(size_t(m.num_faces())), fill(start.begin(), start.end() - 1);
    for (Index f = 0; f < m.num_faces(); ++f) bucket[fill[minv[f]]++] = f;
    for (Index v = 0; v < nv; ++v)
      for (Index i = start[v]; i < start[v + 1]; ++i)
        for (Index j = start[v]; j < i; ++j) {
          const Index f = bucket[i], g = bucket[j];
          if (m.face_size(f) != m.face_size(g)) continue;
          if (SortedCorners(m, f) == SortedCorners(m, g)) {
            add(ProblemKind::duplicate_face, std::max(f, g), "face " + std::to_string(std::max(f, g)) +
                                                             " duplicates face " + std::to_string(std::min(f, g)));
            break;
          }
        }
  }
  // edges: manifold and consistently oriented
  Adjacency adj;
  adj.face_of = face_of_halfedges(m);
  adj.opposite.assign(m.face_indices.size(), kNone);
  VertexStar star;
  star.build(m);
  bool edges_ok = true;
  std::vector<char> reported(m.face_indices.size(), 0);
  for (Index h = 0; h < m.num_halfedges(); ++h) {
    if (reported[h]) continue;
    const Index a = m.face_indices[h], b = adj.target(m, h);
    Index nfwd = 1, nbwd = 0, second_fwd = kNone, first_bwd = kNone;
    for (Index k = star.start[a]; k < star.start[a + 1]; ++k) {
      const Index g = star.he[k];
      if (g != h && adj.target(m, g) == b) { ++nfwd; reported[g] = 1; if (second_fwd == kNone) second_fwd = g; }
    }
    for (Index k = star.start[b]; k < star.start[b + 1]; ++k) {
      const Index g = star.he[k];
      if (adj.target(m, g) == a) { ++nbwd; reported[g] = 1; if (first_bwd == kNone) first_bwd = g; }
    }
    reported[h] = 1;
    if (nfwd + nbwd > 2) {
      edges_ok = false;
      std::string faces;
      for (Index k = star.start[a]; k < star.start[a + 1]; ++k)
        if (adj.target(m, star.he[k]) == b) faces += (faces.empty() ? "" : ", ") + std::to_string(adj.face_of[star.he[k]]);
      for (Index k = star.start[b]; k < star.start[b + 1]; ++k)
        if (adj.target(m, star.he[k]) == a) faces += ", " + std::to_string(adj.face_of[star.he[k]]);
      add(ProblemKind::non_manifold_edge, adj.face_of[h],
          "non-manifold edge (" + std::to_string(std::min(a, b)) + ", " + std::to_string(std::max(a, b)) +
              ") is shared by " + std::to_string(nfwd + nbwd) + " faces (" + faces + ")");
    } else if (nfwd == 2) {
      edges_ok = false;
      add(ProblemKind::inconsistent_orientation, adj.face_of[second_fwd],
          "inconsistent orientation: faces " + std::to_string(adj.face_of[h]) + " and " +
              std::to_string(adj.face_of[second_fwd]) + " traverse edge (" + std::to_string(std::min(a, b)) + ", " +
              std::to_string(std::max(a, b)) + ") in the same direction");
    } else if (nbwd == 1) {
      adj.opposite[h] = first_bwd; adj.opposite[first_bwd] = h;
    }
  }
  if (!edges_ok) return r;
  // vertices: the faces around each vertex must form one fan (disk or half-disk)
  std::vector<char> visited(m.face_indices.size(), 0);
  for (Index v = 0; v < nv; ++v) {
    const Index k0 = star.start[v], k1 = star.start[v + 1];
    Index fans = 0;
    for (Index k = k0; k < k1; ++k) {
      const Index h0 = star.he[k];
      if (visited[h0]) continue;
      ++fans;
      // rotate both ways around v: forward h -> opp(prev(h)), backward h -> next(opp(h))
      for (Index h = h0; h != kNone && !visited[h];) {
        visited[h] = 1;
        h = adj.opposite[adj.prev(m, h)];
      }
      for (Index h = h0;;) {
        const Index o = adj.opposite[h];
        if (o == kNone) break;
        const Index g = adj.next(m, o);
        if (visited[g]) break;
        visited[g] = 1;
        h = g;
      }
    }
    if (fans > 1)
      add(ProblemKind::non_manifold_vertex, v, "non-manifold vertex " + std::to_string(v) + ": its faces form " +
                                                   std::to_string(fans) + " separate fans");
  }
  if (r.ok() && adj_out) *adj_out = std::move(adj);
  return r;
}
}  // namespace detail

ValidationReport validate(const Mesh& m, const ValidateParams& params) { return detail::validate_impl(m, params, nullptr); }

std::string RepairReport::summary() const {
  std::string s;
  auto item = [&](size_t n, const char* what) {
    if (n) s += (s.empty() ? "" : ", ") + std::to_string(n) + " " + what;
  };
  item(welded_vertices, "vertices welded");
  item(dropped_bad_index, "faces with bad indices dropped");
  item(dropped_non_finite, "faces with non-finite vertices dropped");
  item(dropped_degenerate, "degenerate faces dropped");
  item(dropped_duplicates, "duplicate faces dropped");
  item(non_manifold_edges_split, "faces dropped at non-manifold edges");
  item(flipped_faces, "faces flipped");
  item(dropped_unreferenced, "unreferenced vertices dropped");
  return s.empty() ? "nothing to repair" : s;
}

Status repair(const Mesh& in, Mesh& out, const RepairParams& p, RepairReport* report) {
  RepairReport rep;
  if (!(p.weld_tolerance >= 0) || !std::isfinite(p.weld_tolerance))
    return error(Code::invalid_argument, "repair: weld_tolerance must be finite and >= 0");
  const Index nv = in.num_vertices();
  // 1. weld: map every vertex to a representative (first occurrence wins: deterministic)
  std::vector<Index> rep_of(static_cast<size_t>(nv));
  for (Index v = 0; v < nv; ++v) rep_of[v] = v;
  if (p.weld) {
    struct Key { int64_t x, y, z; bool operator==(const Key& o) const { return x == o.x && y == o.y && z == o.z; } };
    struct KeyHash { size_t operator()(const Key& k) const {
      return size_t((uint64_t(k.x) * 73856093ULL) ^ (uint64_t(k.y) * 19349663ULL) ^ (uint64_t(k.z) * 83492791ULL)); } };
    if (p.weld_tolerance == 0) {
      std::vector<std::pair<std::array<double, 3>, Index>> s;
      s.reserve(size_t(nv));
      for (Index v = 0; v < nv; ++v)
        if (finite3(in.positions[v])) s.push_back({{in.positions[v].x(), in.positions[v].y(), in.positions[v].z()}, v});
      std::sort(s.begin(), s.end());
      for (size_t i = 1; i < s.size(); ++i)
        if (s[i].first == s[i - 1].first) { rep_of[s[i].second] = rep_of[s[i - 1].second]; ++rep.welded_vertices; }
    } else {
      // grid of cell = tolerance; compare against the 27 neighbouring cells
      std::vector<std::pair<Key, Index>> cells;
      const double t = p.weld_tolerance;
      auto key = [&](const Vec3& q) { return Key{int64_t(std::floor(q.x() / t)), int64_t(std::floor(q.y() / t)), int64_t(std::floor(q.z() / t))}; };
      std::vector<std::pair<std::array<int64_t, 3>, Index>> sorted;
      for (Index v = 0; v < nv; ++v)
        if (finite3(in.positions[v])) { Key k = key(in.positions[v]); sorted.push_back({{k.x, k.y, k.z}, v}); }
      std::sort(sorted.begin(), sorted.end());
      auto find_cell = [&](const std::array<int64_t, 3>& k) {
        return std::lower_bound(sorted.begin(), sorted.end(), std::make_pair(k, Index(-1)));
      };
      for (Index v = 0; v < nv; ++v) {
        if (!finite3(in.positions[v])) continue;
        const Key k = key(in.positions[v]);
        Index best = v;
        for (int dx = -1; dx <= 1; ++dx) for (int dy = -1; dy <= 1; ++dy) for (int dz = -1; dz <= 1; ++dz) {
          const std::array<int64_t, 3> c{k.x + dx, k.y + dy, k.z + dz};
          for (auto it = find_cell(c); it != sorted.end() && it->first == c; ++it) {
            const Index u = it->second;
            if (u < best && rep_of[u] == u && (in.positions[u] - in.positions[v]).norm() <= t) best = u;
          }
        }
        if (best != v) { rep_of[v] = best; ++rep.welded_vertices; }
      }
    }
  }
  // 2. faces: remap, drop bad ones
  std::vector<std::vector<Index>> faces;
  faces.reserve(size_t(std::max<Index>(0, in.num_faces())));
  const bool rows_ok = !in.face_offsets.empty() && size_t(in.face_offsets.back()) == in.face_indices.size();
  if (!rows_ok) return error(Code::invalid_mesh, "repair: face offsets do not match the index array");
  for (Index f = 0; f < in.num_faces(); ++f) {
    if (in.face_offsets[f + 1] < in.face_offsets[f]) return error(Code::invalid_mesh, "repair: face offsets decrease at face " + std::to_string(f));
    std::vector<Index> c;
    bool bad = false, nonfinite = false;
    for (Index i = 0; i < in.face_size(f); ++i) {
      const Index v = in.face_vertex(f, i);
      if (v < 0 || v >= nv) { bad = true; break; }
      if (!finite3(in.positions[v])) nonfinite = true;
      const Index r = rep_of[v];
      if (c.empty() || c.back() != r) c.push_back(r);
    }
    if (bad) { ++rep.dropped_bad_index; continue; }
    if (nonfinite && p.drop_non_finite) { ++rep.dropped_non_finite; continue; }
    while (c.size() > 1 && c.front() == c.back()) c.pop_back();
    std::vector<Index> sorted = c;
    std::sort(sorted.begin(), sorted.end());
    const bool repeats = std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end();
    bool zero_area = false;
    if (c.size() >= 3 && !repeats) {
      Vec3 a = Vec3::Zero(), ctr = Vec3::Zero();
      for (Index v : c) ctr += in.positions[v];
      ctr /= double(c.size());
      for (size_t i = 0; i < c.size(); ++i) a += (in.positions[c[i]] - ctr).cross(in.positions[c[(i + 1) % c.size()]] - ctr);
      zero_area = a.squaredNorm() == 0.0;
    }
    if (p.drop_degenerate && (c.size() < 3 || repeats || zero_area)) { ++rep.dropped_degenerate; continue; }
    faces.push_back(std::move(c));
  }
  // 3. duplicates (same vertex set): keep the first
  if (p.drop_duplicates) {
    std::vector<std::pair<std::vector<Index>, Index>> keyed(faces.size());
    for (size_t f = 0; f < faces.size(); ++f) {
      keyed[f].first = faces[f];
      std::sort(keyed[f].first.begin(), keyed[f].first.end());
      keyed[f].second = Index(f);
    }
    std::sort(keyed.begin(), keyed.end());
    std::vector<char> drop(faces.size(), 0);
    for (size_t i = 1; i < keyed.size(); ++i)
      if (keyed[i].first == keyed[i - 1].first) { drop[keyed[i].second] = 1; ++rep.dropped_duplicates; }
    std::vector<std::vector<Index>> kept;
    for (size_t f = 0; f < faces.size(); ++f) if (!drop[f]) kept.push_back(std::move(faces[f]));
    faces.swap(kept);
  }
  // 4. undirected edges -> incident (face, corner); drop faces beyond two per edge
  struct EdgeUse { Index a, b, face, corner; };
  auto collect = [&](std::vector<EdgeUse>& uses) {
    uses.clear();
    for (size_t f = 0; f < faces.size(); ++f)
      for (size_t i = 0; i < faces[f].size(); ++i) {
        const Index u = faces[f][i], w = faces[f][(i + 1) % faces[f].size()];
        uses.push_back({std::min(u, w), std::max(u, w), Index(f), Index(i)});
      }
    std::sort(uses.begin(), uses.end(), [](const EdgeUse& x, const EdgeUse& y) {
      return x.a != y.a ? x.a < y.a : x.b != y.b ? x.b < y.b : x.face < y.face;
    });
  };
  std::vector<EdgeUse> uses;
  collect(uses);
  {
    std::vector<char> drop(faces.size(), 0);
    for (size_t i = 0; i < uses.size();) {
      size_t j = i;
      while (j < uses.size() && uses[j].a == uses[i].a && uses[j].b == uses[i].b) ++j;
      Index alive = 0;
      for (size_t k = i; k < j; ++k) {
        if (drop[uses[k].face]) continue;
        if (++alive > 2) { drop[uses[k].face] = 1; ++rep.non_manifold_edges_split; }
      }
      i = j;
    }
    if (rep.non_manifold_edges_split) {
      std::vector<std::vector<Index>> kept;
      for (size_t f = 0; f < faces.size(); ++f) if (!drop[f]) kept.push_back(std::move(faces[f]));
      faces.swap(kept);
      collect(uses);
    }
  }
  // 5. orientation: breadth-first, flipping neighbours that run a shared edge the same way
  if (p.orient) {
    std::vector<std::vector<std::pair<Index, Index>>> nbr(faces.size());  // (other face, same-direction?)
    for (size_t i = 0; i < uses.size();) {
      size_t j = i;
      while (j < uses.size() && uses[j].a == uses[i].a && uses[j].b == uses[i].b) ++j;
      if (j - i == 2) {
        const EdgeUse &x = uses[i], &y = uses[i + 1];
        auto dir = [&](const EdgeUse& e) { return faces[e.face][e.corner] == e.a; };
        const Index same = dir(x) == dir(y) ? 1 : 0;
        nbr[x.face].push_back({y.face, same});
        nbr[y.face].push_back({x.face, same});
      }
      i = j;
    }
    std::vector<int> flip(faces.size(), -1);
    for (size_t s = 0; s < faces.size(); ++s) {
      if (flip[s] != -1) continue;
      flip[s] = 0;
      std::vector<Index> q{Index(s)};
      for (size_t qi = 0; qi < q.size(); ++qi) {
        const Index f = q[qi];
        for (auto [g, same] : nbr[f]) {
          const int want = flip[f] ^ int(same);
          if (flip[g] == -1) { flip[g] = want; q.push_back(g); }
          else if (flip[g] != want)
            return error(Code::invalid_mesh, "repair: the component holding face " + std::to_string(s) +
                                                 " is not orientable (Moebius-like); it cannot be oriented consistently");
        }
      }
    }
    for (size_t f = 0; f < faces.size(); ++f)
      if (flip[f] == 1) { std::reverse(faces[f].begin(), faces[f].end()); ++rep.flipped_faces; }
  }
  // 6. output, dropping unreferenced vertices
  out.clear();
  std::vector<Index> new_id(size_t(nv), kNone);
  if (!p.drop_unreferenced)
    for (Index v = 0; v < nv; ++v) if (rep_of[v] == v) new_id[v] = out.add_vertex(in.positions[v]);
  for (auto& c : faces) {
    for (Index& v : c) {
      if (new_id[v] == kNone) new_id[v] = out.add_vertex(in.positions[v]);
      v = new_id[v];
    }
    out.add_face(c.data(), Index(c.size()));
  }
  if (p.drop_unreferenced) {
    Index distinct = 0;
    for (Index v = 0; v < nv; ++v) distinct += rep_of[v] == v;
    rep.dropped_unreferenced = size_t(distinct - out.num_vertices());
  }
  if (report) *report = rep;
  return Status::Ok();
}

}  // namespace nuc
// ---- 40_path.hpp (implementation) ------------------------------------------
namespace nuc {
double Path::length() const {
  double L = 0;
  for (Index s = 0; s + 1 < Index(segment_offsets.size()); ++s)
    for (Index i = segment_offsets[s] + 1; i < segment_offsets[s + 1]; ++i)
      L += (waypoints[i].position - waypoints[i - 1].position).norm();
  return L;
}

std::string path_to_csv(const Path& path) {
  std::string out = "x,y,z,nx,ny,nz\n";
  char buf[256];
  for (Index s = 0; s < path.num_segments(); ++s) {
    if (s > 0) out += "# segment\n";
    for (Index i = path.segment_offsets[s]; i < path.segment_offsets[s + 1]; ++i) {
      const Waypoint& w = path.waypoints[i];
      std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", w.position.x(), w.position.y(),
                    w.position.z(), w.normal.x(), w.normal.y(), w.normal.z());
      out += buf;
    }
  }
  return out;
}

Status path_from_csv(const std::string& text, Path& out, const std::string& name) {
  Path path;
  size_t pos = 0, line_no = 0;
  int columns = 0;
  bool header_seen = false;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos) continue;
    if (line[first] == '#') {
      if (line.find("segment", first) != std::string::npos) path.end_segment();
      continue;
    }
    double v[6];
    int n = 0;
    const char* c = line.c_str();
    bool numeric = true;
    while (true) {
      while (*c == ' ' || *c == '\t') ++c;
      char* e = nullptr;
      const double x = std::strtod(c, &e);
      if (e == c) { numeric = false; break; }
      if (n < 6) v[n] = x;
      ++n;
      c = e;
      while (*c == ' ' || *c == '\t') ++c;
      if (*c == ',') { ++c; continue; }
      if (*c != '\0') numeric = false;
      break;
    }
    const std::string where = name + ":" + std::to_string(line_no) + ": ";
    if (!numeric) {
      if (!header_seen && path.waypoints.empty()) { header_seen = true; continue; }
      return error(Code::parse_error, where + "expected comma-separated numbers");
    }
    if (n != 3 && n != 6) return error(Code::parse_error, where + "expected 3 or 6 columns, got " + std::to_string(n));
    if (columns == 0) columns = n;
    if (n != columns) return error(Code::parse_error, where + "expected " + std::to_string(columns) + " columns like the first row, got " + std::to_string(n));
    Waypoint w;
    w.position = Vec3(v[0], v[1], v[2]);
    w.normal = n == 6 ? Vec3(v[3], v[4], v[5]) : Vec3(Vec3::Zero());
    if (!finite3(w.position) || !finite3(w.normal)) return error(Code::parse_error, where + "non-finite value");
    if (n == 6) {
      const double len = w.normal.norm();
      if (!(len > 0)) return error(Code::parse_error, where + "zero normal");
      w.normal /= len;
    }
    path.waypoints.push_back(w);
  }
  path.end_segment();
  out = std::move(path);
  return Status::Ok();
}

Status write_path_csv(const std::string& file, const Path& path) {
  std::FILE* f = std::fopen(file.c_str(), "wb");
  if (!f) return error(Code::io_error, "cannot open '" + file + "' for writing: " + std::strerror(errno));
  const std::string text = path_to_csv(path);
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  if (std::fclose(f) != 0 || !ok) return error(Code::io_error, "cannot write '" + file + "'");
  return Status::Ok();
}

Status read_path_csv(const std::string& file, Path& path) {
  std::FILE* f = std::fopen(file.c_str(), "rb");
  if (!f) return error(Code::io_error, "cannot open '" + file + "': " + std::strerror(errno));
  std::string text;
  char buf[1 << 16];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) text.append(buf, n);
  const bool err = std::ferror(f) != 0;
  std::fclose(f);
  if (err) return error(Code::io_error, "cannot read '" + file + "'");
  return path_from_csv(text, path, file);
}
}  // namespace nuc
// ---- 45_skeleton.hpp (implementation) --------------------------------------
namespace nuc {

Vec3 subfacet_center(const Mesh& m, Index f, Index k) {
  const Index n = m.face_size(f);
  const Vec3 b = m.face_centroid(f);
  return 0.25 * b + 0.125 * m.positions[m.face_vertex(f, k)] + 0.5 * m.positions[m.face_vertex(f, (k + 1) % n)] +
         0.125 * m.positions[m.face_vertex(f, (k + 2) % n)];
}

std::vector<Vec3> vertex_normals(const Mesh& m) {
  std::vector<Vec3> n(size_t(m.num_vertices()), Vec3::Zero());
  for (Index f = 0; f < m.num_faces(); ++f) {
    const Vec3 a = m.face_area_vector(f);
    for (Index i = 0; i < m.face_size(f); ++i) n[m.face_vertex(f, i)] += a;
  }
  for (Vec3& v : n) {
    const double l = v.norm();
    v = l > 0 ? Vec3(v / l) : Vec3(Vec3::UnitZ());
  }
  return n;
}

Status subdivide(const Mesh& m, Mesh& q) {
  Adjacency adj;
  if (Status st = detail::validate_impl(m, ValidateParams{}, &adj).status(); !st) return st;
  q.clear();
  q.positions = m.positions;
  // one midpoint per undirected edge: the lower half-edge id of a twin pair owns it
  std::vector<Index> mid(m.face_indices.size(), kNone);
  for (Index h = 0; h < m.num_halfedges(); ++h) {
    const Index o = adj.opposite[h];
    if (o != kNone && o < h) { mid[h] = mid[o]; continue; }
    mid[h] = q.add_vertex(0.5 * (m.positions[adj.source(m, h)] + m.positions[adj.target(m, h)]));
  }
  std::vector<Index> bary(size_t(m.num_faces()));
  for (Index f = 0; f < m.num_faces(); ++f) bary[f] = q.add_vertex(m.face_centroid(f));
  q.face_indices.reserve(4 * m.face_indices.size());
  q.face_offsets.reserve(m.face_indices.size() + 1);
  for (Index f = 0; f < m.num_faces(); ++f) {
    const Index n = m.face_size(f), o = m.face_offsets[f];
    for (Index k = 0; k < n; ++k)
      q.add_face({bary[f], mid[o + k], m.face_vertex(f, (k + 1) % n), mid[o + (k + 1) % n]});
  }
  return Status::Ok();
}

const char* strategy_name(SkeletonStrategy s) noexcept {
  switch (s) {
    case SkeletonStrategy::paper: return "paper";
    case SkeletonStrategy::breadth_first: return "bfs";
  }
  return "unknown";
}

bool parse_strategy(const std::string& s, SkeletonStrategy& out) {
  if (s == "paper" || s == "dfs") { out = SkeletonStrategy::paper; return true; }
  if (s == "bfs" || s == "breadth-first") { out = SkeletonStrategy::breadth_first; return true; }
  return false;
}

namespace detail {

// Grows a spanning tree of the facets of one component from `root`, never using the
// dual edge through half-edge `banned` (the root's open edge). parent_he[f] = the
// half-edge of f that leads to its parent (kNone for the root). Returns the number of
// facets reached. Linear: each half-edge is looked at a bounded number of times.
inline Index grow_tree(const Mesh& m, const Adjacency& adj, Index root, Index banned, SkeletonStrategy strategy,
                       std::vector<Index>& parent_he, std::vector<Index>& touched) {
  Index reached = 1;
  parent_he[root] = kNone;
  touched.push_back(root);
  const Index banned_twin = banned == kNone ? kNone : adj.opposite[banned];
  auto usable = [&](Index h) { return h != banned && h != banned_twin && adj.opposite[h] != kNone; };
  // first edge looked at in f: the one after its parent edge (the paper's "first
  // uncovered adjacent facet" in edge order, starting where we came in)
  auto first_edge = [&](Index f) {
    const Index p = parent_he[f];
    return p == kNone ? (banned != kNone && adj.face_of[banned] == f ? adj.next(m, banned) : m.face_offsets[f])
                      : adj.next(m, p);
  };
  if (strategy == SkeletonStrategy::breadth_first) {
    std::vector<Index> queue{root};
    for (size_t qi = 0; qi < queue.size(); ++qi) {
      const Index f = queue[qi];
      Index h = first_edge(f);
      for (Index c = 0; c < m.face_size(f); ++c, h = adj.next(m, h)) {
        if (!usable(h)) continue;
        const Index o = adj.opposite[h], g = adj.face_of[o];
        if (parent_he[g] != kNone - 1) continue;  // already in the tree
        parent_he[g] = o;
        touched.push_back(g);
        ++reached;
        queue.push_back(g);
      }
    }
    return reached;
  }
  // depth first with an explicit stack of (facet, edges left to look at, cursor)
  struct Frame { Index f, left, h; };
  std::vector<Frame> stack;
  stack.push_back({root, m.face_size(root), first_edge(root)});
  while (!stack.empty()) {
    Frame& fr = stack.back();
    if (fr.left == 0) { stack.pop_back(); continue; }
    const Index h = fr.h;
    fr.h = adj.next(m, h);
    --fr.left;
    if (!usable(h)) continue;
    const Index o = adj.opposite[h], g = adj.face_of[o];
    if (parent_he[g] != kNone - 1) continue;
    parent_he[g] = o;
    touched.push_back(g);
    ++reached;
    stack.push_back({g, m.face_size(g) - 1, adj.next(m, o)});
  }
  return reached;
}

}  // namespace detail

Status coverage_skeleton(const Mesh& m, const SkeletonParams& params, Path& path, SkeletonInfo* info) {
  path.clear();
  Adjacency adj;
  if (Status st = detail::validate_impl(m, ValidateParams{}, &adj).status(); !st) return st;
  const Index nf = m.num_faces();
  if (params.start_facet != kNone && (params.start_facet < 0 || params.start_facet >= nf))
    return error(Code::invalid_argument, "skeleton: start_facet " + std::to_string(params.start_facet) +
                                             " out of range [0, " + std::to_string(nf) + ")");
  const Topology topo = compute_topology(m, adj);
  const std::vector<Vec3> vn = params.surface ? std::vector<Vec3>() : vertex_normals(m);
  // component order: the pinned start's component first, then by lowest facet index
  std::vector<Index> comp_root(size_t(topo.components), kNone), comp_size(size_t(topo.components), 0);
  std::vector<Index> comp_boundary_he(size_t(topo.components), kNone);
  for (Index f = 0; f < nf; ++f) {
    const Index c = topo.face_component[f];
    ++comp_size[c];
    if (comp_root[c] == kNone) comp_root[c] = f;
    if (comp_boundary_he[c] == kNone)
      for (Index h = m.face_offsets[f]; h < m.face_offsets[f + 1]; ++h)
        if (adj.opposite[h] == kNone) { comp_boundary_he[c] = h; break; }
  }
  std::vector<Index> order;
  if (params.start_facet != kNone) order.push_back(topo.face_component[params.start_facet]);
  for (Index c = 0; c < topo.components; ++c)
    if (order.empty() || c != order[0]) order.push_back(c);

  std::vector<Index> parent_he(size_t(nf), kNone - 1), touched;  // kNone - 1 = not in the tree
  path.waypoints.reserve(m.face_indices.size());
  if (info) *info = SkeletonInfo{nf, m.num_halfedges(), topo.components, {}};

  for (Index c : order) {
    // Theorem 1: the root facet's open edge (where the walk starts and ends) must leave
    // the rest of the component connected. A boundary edge always does; on a closed
    // surface every dual edge lies on a cycle (around a vertex), so any edge does, but
    // we verify by growing the tree and try the next edge if the component is not reached.
    std::vector<std::pair<Index, Index>> candidates;  // (root, open half-edge)
    if (params.start_facet != kNone && c == topo.face_component[params.start_facet]) {
      const Index f = params.start_facet;
      for (Index h = m.face_offsets[f]; h < m.face_offsets[f + 1]; ++h)
        if (adj.opposite[h] == kNone) candidates.push_back({f, h});
      for (Index h = m.face_offsets[f]; h < m.face_offsets[f + 1]; ++h)
        if (adj.opposite[h] != kNone) candidates.push_back({f, h});
    } else if (comp_boundary_he[c] != kNone) {
      candidates.push_back({adj.face_of[comp_boundary_he[c]], comp_boundary_he[c]});
    } else {
      const Index f = comp_root[c];
      for (Index h = m.face_offsets[f]; h < m.face_offsets[f + 1]; ++h) candidates.push_back({f, h});
    }
    Index root = kNone, open = kNone;
    for (auto [f, h] : candidates) {
      for (Index g : touched) parent_he[g] = kNone - 1;
      touched.clear();
      if (detail::grow_tree(m, adj, f, h, params.strategy, parent_he, touched) == comp_size[c]) {
        root = f; open = h;
        break;
      }
    }
    if (root == kNone)
      return error(Code::internal, "skeleton: no spanning tree leaves the start facet's open edge free (component of facet " +
                                       std::to_string(comp_root[c]) + ")");
    if (info) info->start_facets.push_back(root);
    // Walk around the tree: in facet f entered at quad s, emit q_s, q_{s+1}, ... and
    // before stepping from q_{k-1} to q_k across the spoke to edge e_k, descend into the
    // child behind e_k (if any), entering it at the quad holding v_k. Explicit stack.
    struct Frame { Index f, s, t; };
    std::vector<Frame> stack;
    const Index root_start = open - m.face_offsets[root];  // q_s..q_{s-1}: spoke s is never crossed
    stack.push_back({root, root_start, 0});
    while (!stack.empty()) {
      Frame& fr = stack.back();
      const Index n = m.face_size(fr.f);
      if (fr.t == n) { stack.pop_back(); continue; }
      const Index k = (fr.s + fr.t) % n;
      if (fr.t > 0) {
        // crossing spoke k between q_{k-1} and q_k: a child behind edge e_k?
        const Index h = m.face_offsets[fr.f] + k;
        const Index o = adj.opposite[h];
        if (o != kNone && parent_he[adj.face_of[o]] == o && adj.face_of[o] != fr.f) {
          const Index g = adj.face_of[o];
          parent_he[g] = kNone - 2;  // mark as visited so we do not descend twice
          stack.push_back({g, o - m.face_offsets[g], 0});
          continue;
        }
      }
      Waypoint w;
      w.facet = fr.f;
      w.corner = k;
      w.position = subfacet_center(m, fr.f, k);
      if (params.surface) {
        const SurfacePoint sp = params.surface->closest_point(w.position);
        w.position = sp.position;
        w.normal = sp.normal;
      } else {
        const Index a = m.face_vertex(fr.f, k), b = m.face_vertex(fr.f, (k + 1) % n), d = m.face_vertex(fr.f, (k + 2) % n);
        Vec3 nb = Vec3::Zero();
        for (Index i = 0; i < n; ++i) nb += vn[m.face_vertex(fr.f, i)];
        const Vec3 nrm = 0.25 * nb / double(n) + 0.125 * vn[a] + 0.5 * vn[b] + 0.125 * vn[d];
        w.normal = nrm.norm() > 0 ? Vec3(nrm.normalized()) : Vec3(m.face_area_vector(fr.f).normalized());
      }
      path.waypoints.push_back(w);
      ++fr.t;
    }
    path.end_segment();
  }
  if (path.size() != m.num_halfedges())
    return error(Code::internal, "skeleton: visited " + std::to_string(path.size()) + " of " +
                                     std::to_string(m.num_halfedges()) + " sub-facets");
  return Status::Ok();
}

}  // namespace nuc

#endif // NUC_IMPLEMENTATION
