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
//   Mesh file I/O: OBJ, OFF, STL, PLY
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

// ---- 25_io.hpp -------------------------------------------------------------
namespace nuc {

// [SECTION] Mesh file I/O: OBJ, OFF, STL, PLY
/// Mesh file formats. For reading, the three PLY values are equivalent (the PLY header
/// names its encoding); `automatic` means: from the file extension when there is a
/// known one, else from the content (detect_mesh_format()).
enum class MeshFormat : int {
  automatic = 0, obj, off, stl_ascii, stl_binary, ply_ascii, ply_binary_le, ply_binary_be
};
const char* mesh_format_name(MeshFormat f) noexcept;

struct ReadParams {
  MeshFormat format = MeshFormat::automatic;
  /// STL stores three corners per triangle and no indices. With weld_stl, corners with
  /// equal coordinates (bitwise, after -0 == +0) become one vertex; vertices are numbered
  /// in order of first occurrence. Without it, every triangle gets 3 fresh vertices.
  bool weld_stl = true;
};

struct WriteParams {
  /// automatic: from the extension (.obj, .off, .stl -> stl_binary, .ply -> ply_binary_le).
  MeshFormat format = MeshFormat::automatic;
  /// Significant digits of coordinates in text formats (1..17). 17 (the default) writes the
  /// shortest text that reads back to the identical double (exact round trip).
  int precision = 17;
  /// PLY only (ignored by the other formats): per-vertex red, green, blue (uchar).
  const std::vector<std::array<uint8_t, 3>>* vertex_colors = nullptr;
  /// PLY (float nx, ny, nz) and OBJ (vn, referenced as v//vn); ignored by OFF and STL.
  /// STL always gets computed facet normals.
  const std::vector<Vec3>* vertex_normals = nullptr;
};

/// Format from the file name's extension (case-insensitive): .obj, .off, .stl (binary),
/// .ply (binary little endian); MeshFormat::automatic if the extension is unknown.
MeshFormat mesh_format_from_path(const std::string& path);

/// Format from the content: "ply" magic (encoding from the format line), binary STL by
/// size (84 + 50 n bytes), "OFF"-type header, ASCII STL ("solid" and no NUL byte), OBJ
/// (first keyword is an OBJ keyword). MeshFormat::automatic if none matches.
MeshFormat detect_mesh_format(const void* data, size_t size);

/// Reads a mesh file (the whole file is read into memory first).
/// - OBJ: v, f (v, v/vt, v//vn, v/vt/vn, negative = relative); other statements are
///   ignored, but a file with none of v / f is rejected (not an OBJ file).
/// - OFF (also COFF, NOFF, STOFF, ...; no header line also accepted): trailing per-vertex
///   and per-face values (colours) ignored.
/// - STL: binary if the size is 84 + 50 n, else ASCII unless the file holds NUL bytes.
/// - PLY: ascii / binary LE / binary BE; vertex x, y, z of any scalar type; face list
///   "vertex_indices" (or "vertex_index") with integer count and index types; other
///   properties and elements are skipped. Bytes after the last element are ignored.
/// Faces need >= 3 corners; indices must be in range (checked here for every format).
/// NaN/Inf coordinates are kept (validate() reports them).
/// @return Code::io_error (cannot open/read), Code::parse_error (malformed: the message
///   names the line, or the element and byte offset in binary files), Code::unsupported
///   (more than 2^31-1 vertices/indices, 4OFF/nOFF/binary OFF), Code::invalid_argument.
///   On failure `out` is left empty. Allocation is bounded by a small multiple of the
///   file size: counts declared in headers are checked against the bytes present.
Status read_mesh(const std::string& path, Mesh& out, const ReadParams& params = {});

/// Reads from a buffer. `name` is used in messages. With MeshFormat::automatic the content
/// decides (detect_mesh_format()); Code::parse_error if it is not recognised.
Status read_mesh_from_memory(const void* data, size_t size, Mesh& out, const ReadParams& params = {},
                             const std::string& name = "<memory>");

/// Writes a mesh. STL output is triangulated (fan from corner 0) with computed facet
/// normals; binary STL stores floats (coordinates are rounded to float). Text formats
/// are locale-independent. The mesh must have valid indices and faces of >= 3 corners
/// (Code::invalid_mesh otherwise). Code::io_error if the file cannot be written (it may
/// then be left partly written).
Status write_mesh(const std::string& path, const Mesh& m, const WriteParams& params = {});

/// Writes into a string (binary formats too). params.format must not be automatic.
Status write_mesh_to_memory(std::string& out, const Mesh& m, const WriteParams& params);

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
// ---- 25_io.hpp (implementation) --------------------------------------------
#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <string_view>
#include <system_error>

// Floating-point <charconv> (locale-independent, exact) where the standard library has
// it (libstdc++ >= 11, MSVC); elsewhere strtod/snprintf, which assume LC_NUMERIC = "C".
#if !defined(NUC_IO_NO_CHARCONV) && defined(__cpp_lib_to_chars) && __cpp_lib_to_chars >= 201611L
#define NUC_IO_CHARCONV 1
#else
#define NUC_IO_CHARCONV 0
#endif

namespace nuc {
namespace detail {
namespace meshio {

using sv = std::string_view;
constexpr uint64_t kMaxIndex = uint64_t(std::numeric_limits<Index>::max());

inline bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }
inline bool is_space(char c) { return is_blank(c) || c == '\n'; }
inline char lower(char c) { return (c >= 'A' && c <= 'Z') ? char(c - 'A' + 'a') : c; }
inline bool ieq(sv a, sv b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (lower(a[i]) != lower(b[i])) return false;
  return true;
}
inline std::string num(uint64_t v) { return std::to_string(v); }
inline std::string snum(long long v) { return std::to_string(v); }

/// A token for a message: at most 40 characters, non-printable bytes as \xNN.
std::string quote(sv t) {
  static const char* hex = "0123456789abcdef";
  std::string s = "'";
  const size_t n = std::min<size_t>(t.size(), 40);
  for (size_t i = 0; i < n; ++i) {
    const unsigned char c = static_cast<unsigned char>(t[i]);
    if (c >= 32 && c < 127) s += char(c);
    else { s += "\\x"; s += hex[c >> 4]; s += hex[c & 15]; }
  }
  if (t.size() > n) s += "...";
  return s + "'";
}

Status at_line(const std::string& name, size_t line, const std::string& msg, Code c = Code::parse_error) {
  return error(c, name + ":" + num(line) + ": " + msg);
}
Status at_byte(const std::string& name, size_t offset, const std::string& msg) {
  return error(Code::parse_error, name + ": byte " + num(offset) + ": " + msg);
}
Status plain(const std::string& name, const std::string& msg, Code c = Code::parse_error) {
  return error(c, name + ": " + msg);
}
Status too_many(const std::string& name, const char* what) {
  return plain(name, std::string("too many ") + what + " (nuc indices are 32-bit: at most " + num(kMaxIndex) + ")",
               Code::unsupported);
}

// ---- numbers --------------------------------------------------------------------
/// Value of a syntactically valid decimal that over- or underflows a double: the sign of
/// its decimal exponent decides (overflow needs >= 309, underflow <= -324).
double out_of_range_value(const char* b, const char* e) {
  const bool neg = (b < e && *b == '-');
  if (b < e && (*b == '-' || *b == '+')) ++b;
  // decimal exponent of the first non-zero digit of the mantissa
  long long lead = 0, int_digits = 0, frac_pos = 0;
  bool found = false, in_frac = false;
  const char* p = b;
  for (; p < e && ((*p >= '0' && *p <= '9') || *p == '.'); ++p) {
    if (*p == '.') { in_frac = true; continue; }
    if (in_frac) ++frac_pos;
    else if (found) ++int_digits;
    if (!found && *p != '0') {
      found = true;
      if (in_frac) lead = -frac_pos;
    }
  }
  if (found && lead == 0) lead = int_digits;  // found in the integer part
  long long ex = 0;
  if (p < e && (*p == 'e' || *p == 'E')) {
    ++p;
    bool eneg = false;
    if (p < e && (*p == '-' || *p == '+')) eneg = (*p++ == '-');
    for (; p < e && *p >= '0' && *p <= '9'; ++p) ex = std::min<long long>(ex * 10 + (*p - '0'), 100000000LL);
    if (eneg) ex = -ex;
  }
  const double mag = (found && lead + ex >= 0) ? std::numeric_limits<double>::infinity() : 0.0;
  return neg ? -mag : mag;
}

/// Parses a whole token as a double: decimal or nan/inf forms, optional sign.
bool parse_double(sv t, double& v) {
  if (t.empty()) return false;
  const char* b = t.data();
  const char* e = b + t.size();
  if (*b == '+') {
    ++b;
    if (b == e || *b == '+' || *b == '-') return false;
  }
#if NUC_IO_CHARCONV
  const auto r = std::from_chars(b, e, v);
  if (r.ptr != e) return false;
  if (r.ec == std::errc::result_out_of_range) { v = out_of_range_value(b, e); return true; }
  return r.ec == std::errc();
#else
  for (const char* q = b; q < e; ++q)
    if (*q == 'x' || *q == 'X' || is_space(*q)) return false;  // no hex floats, as from_chars
  char small[128];
  std::string big;
  const char* s;
  if (e - b < 127) { std::memcpy(small, b, size_t(e - b)); small[e - b] = 0; s = small; }
  else { big.assign(b, e); s = big.c_str(); }
  char* endp = nullptr;
  v = std::strtod(s, &endp);
  return endp == s + (e - b);
#endif
}

/// Parses a whole token as a decimal integer, optional sign.
bool parse_int(sv t, long long& v) {
  if (t.empty()) return false;
  const char* b = t.data();
  const char* e = b + t.size();
  if (*b == '+') {
    ++b;
    if (b == e || *b == '-' || *b == '+') return false;
  }
  const auto r = std::from_chars(b, e, v);
  return r.ec == std::errc() && r.ptr == e;
}

class NumberWriter {
 public:
  explicit NumberWriter(int precision) : precision_(precision) {}
  void put(std::string& s, double v) const {
    char buf[64];
#if NUC_IO_CHARCONV
    const auto r = precision_ >= 17 ? std::to_chars(buf, buf + sizeof buf, v)
                                    : std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, precision_);
    s.append(buf, r.ptr);
#else
    const int n = std::snprintf(buf, sizeof buf, "%.*g", precision_ >= 17 ? 17 : precision_, v);
    s.append(buf, size_t(std::max(0, std::min(n, int(sizeof buf) - 1))));
#endif
  }
  void put_float(std::string& s, float v) const {
    char buf[64];
#if NUC_IO_CHARCONV
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    s.append(buf, r.ptr);
#else
    const int n = std::snprintf(buf, sizeof buf, "%.9g", double(v));
    s.append(buf, size_t(std::max(0, std::min(n, int(sizeof buf) - 1))));
#endif
  }
 private:
  int precision_;
};

// ---- text readers -------------------------------------------------------------
/// Splits text into lines ('\n'; a trailing '\r' is blank to the tokeniser).
class LineReader {
 public:
  LineReader(const char* b, const char* e) : p_(b), end_(e) {}
  bool next(sv& line) {
    if (p_ >= end_) return false;
    const char* nl = static_cast<const char*>(std::memchr(p_, '\n', size_t(end_ - p_)));
    const char* le = nl ? nl : end_;
    line = sv(p_, size_t(le - p_));
    p_ = nl ? nl + 1 : end_;
    ++line_;
    return true;
  }
  size_t line() const { return line_; }   ///< number of the line last returned (1-based)
  const char* pos() const { return p_; }
  size_t remaining() const { return size_t(end_ - p_); }
 private:
  const char* p_;
  const char* end_;
  size_t line_ = 0;
};

/// Next blank-separated token of a line.
inline bool next_token(sv& rest, sv& tok) {
  size_t i = 0;
  while (i < rest.size() && is_blank(rest[i])) ++i;
  if (i == rest.size()) { rest = sv(); return false; }
  size_t j = i;
  while (j < rest.size() && !is_blank(rest[j])) ++j;
  tok = rest.substr(i, j - i);
  rest = rest.substr(j);
  return true;
}
inline sv strip_comment(sv line) {
  const size_t h = line.find('#');
  return h == sv::npos ? line : line.substr(0, h);
}
inline bool has_token(sv s) {
  for (char c : s) if (!is_blank(c)) return true;
  return false;
}

/// Whitespace-separated tokens across lines, tracking the line number.
class TokenReader {
 public:
  TokenReader(const char* b, const char* e, size_t first_line = 1) : p_(b), end_(e), line_(first_line) {}
  bool next(sv& tok) {
    const size_t before = line_;
    while (p_ < end_ && is_space(*p_)) { if (*p_ == '\n') ++line_; ++p_; }
    if (p_ == end_) { line_ = before; return false; }  // report EOF on the last line with content
    const char* b = p_;
    while (p_ < end_ && !is_space(*p_)) ++p_;
    tok = sv(b, size_t(p_ - b));
    return true;
  }
  void skip_line() {
    const char* nl = static_cast<const char*>(std::memchr(p_, '\n', size_t(end_ - p_)));
    p_ = nl ? nl : end_;  // the '\n' itself is counted by the next next()
  }
  size_t line() const { return line_; }
  size_t remaining() const { return size_t(end_ - p_); }
 private:
  const char* p_;
  const char* end_;
  size_t line_;
};

// ---- vertex welding for STL -----------------------------------------------------
/// Open-addressing table over positions: exact coordinate equality (-0 == +0).
class Welder {
 public:
  explicit Welder(std::vector<Vec3>& pos) : pos_(pos) { table_.assign(64, kNone); }
  Index insert(const Vec3& p) {
    const Vec3 q(p.x() + 0.0, p.y() + 0.0, p.z() + 0.0);  // -0 + 0 = +0
    if (2 * (pos_.size() + 1) > table_.size()) grow();
    const size_t mask = table_.size() - 1;
    for (size_t i = hash(q) & mask;; i = (i + 1) & mask) {
      const Index k = table_[i];
      if (k == kNone) {
        table_[i] = Index(pos_.size());
        pos_.push_back(q);
        return table_[i];
      }
      if (std::memcmp(pos_[k].data(), q.data(), 3 * sizeof(double)) == 0) return k;
    }
  }
 private:
  static size_t hash(const Vec3& q) {
    uint64_t h = 0x9e3779b97f4a7c15ULL;
    for (int c = 0; c < 3; ++c) {
      uint64_t b;
      std::memcpy(&b, &q[c], 8);
      h = (h ^ b) * 0xbf58476d1ce4e5b9ULL;
      h ^= h >> 31;
    }
    return size_t(h);
  }
  void grow() {
    table_.assign(table_.size() * 2, kNone);
    const size_t mask = table_.size() - 1;
    for (size_t k = 0; k < pos_.size(); ++k) {
      size_t i = hash(pos_[k]) & mask;
      while (table_[i] != kNone) i = (i + 1) & mask;
      table_[i] = Index(k);
    }
  }
  std::vector<Vec3>& pos_;
  std::vector<Index> table_;
};

/// Adds triangle corners to a mesh, welded or not.
class StlBuilder {
 public:
  StlBuilder(Mesh& m, bool weld) : m_(m), weld_(weld), welder_(m.positions) {}
  void corner(const Vec3& p) {
    m_.face_indices.push_back(weld_ ? welder_.insert(p) : m_.add_vertex(p));
  }
  void close_face() { m_.face_offsets.push_back(Index(m_.face_indices.size())); }
 private:
  Mesh& m_;
  bool weld_;
  Welder welder_;
};

// ---- binary helpers ---------------------------------------------------------------
inline uint64_t load_uint(const unsigned char* p, int n, bool big_endian) {
  uint64_t v = 0;
  if (big_endian) for (int i = 0; i < n; ++i) v = (v << 8) | p[i];
  else for (int i = n - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
inline float load_f32(const unsigned char* p, bool be) {
  const uint32_t b = uint32_t(load_uint(p, 4, be));
  float f;
  std::memcpy(&f, &b, 4);
  return f;
}
inline double load_f64(const unsigned char* p, bool be) {
  const uint64_t b = load_uint(p, 8, be);
  double d;
  std::memcpy(&d, &b, 8);
  return d;
}
inline void store_uint(std::string& s, uint64_t v, int n, bool be) {
  char b[8];
  for (int i = 0; i < n; ++i) b[be ? n - 1 - i : i] = char((v >> (8 * i)) & 0xff);
  s.append(b, size_t(n));
}
inline void store_f32(std::string& s, float f, bool be) {
  uint32_t b;
  std::memcpy(&b, &f, 4);
  store_uint(s, b, 4, be);
}
inline void store_f64(std::string& s, double d, bool be) {
  uint64_t b;
  std::memcpy(&b, &d, 8);
  store_uint(s, b, 8, be);
}

// ---- OBJ ------------------------------------------------------------------------
/// Checks the "/vt/vn" tail of an OBJ face corner: up to two parts, each empty or an integer.
bool obj_corner_tail_ok(sv tail) {
  int parts = 0;
  while (!tail.empty()) {
    if (tail[0] != '/' || ++parts > 2) return false;
    tail.remove_prefix(1);
    const size_t k = tail.find('/');
    const sv part = tail.substr(0, k);
    long long dummy;
    if (!part.empty() && !parse_int(part, dummy)) return false;
    tail = k == sv::npos ? sv() : tail.substr(k);
  }
  return true;
}

Status read_obj(const char* b, const char* e, const std::string& name, Mesh& out) {
  Mesh m;
  LineReader lr(b, e);
  sv line;
  uint64_t max_index = 0;   // largest positive index; forward references are checked at the end
  size_t max_index_line = 0;
  size_t first_statement_line = 0;  // to reject non-OBJ content instead of reading nothing
  bool geometry = false;
  while (lr.next(line)) {
    sv rest = strip_comment(line), kw, t;
    if (!next_token(rest, kw)) continue;
    if (!first_statement_line) first_statement_line = lr.line();
    if (kw == "v" || kw == "f" || kw == "fo") geometry = true;
    if (kw == "v") {
      double c[3];
      for (int k = 0; k < 3; ++k) {
        if (!next_token(rest, t))
          return at_line(name, lr.line(), "vertex has " + num(k) + " coordinates, 3 needed");
        if (!parse_double(t, c[k]))
          return at_line(name, lr.line(), "vertex coordinate " + quote(t) + " is not a number");
      }
      double extra;  // optional w or r g b
      while (next_token(rest, t))
        if (!parse_double(t, extra)) return at_line(name, lr.line(), "unexpected " + quote(t) + " after vertex coordinates");
      if (m.positions.size() >= kMaxIndex) return too_many(name, "vertices");
      m.positions.emplace_back(c[0], c[1], c[2]);
    } else if (kw == "f" || kw == "fo") {
      const size_t first = m.face_indices.size();
      const long long nv = static_cast<long long>(m.positions.size());
      while (next_token(rest, t)) {
        const size_t slash = t.find('/');
        const sv vi = t.substr(0, slash);
        long long i;
        if (!parse_int(vi, i) || !obj_corner_tail_ok(slash == sv::npos ? sv() : t.substr(slash)))
          return at_line(name, lr.line(), "face corner " + quote(t) + " is not v, v/vt, v//vn or v/vt/vn");
        if (i == 0) return at_line(name, lr.line(), "face index 0 (OBJ indices start at 1)");
        if (i < 0) {
          if (nv + i < 0)
            return at_line(name, lr.line(), "relative face index " + snum(i) + " refers before the first vertex (" +
                                                snum(nv) + " vertices so far)");
          m.face_indices.push_back(Index(nv + i));
        } else {
          if (uint64_t(i) > kMaxIndex)
            return at_line(name, lr.line(), "face index " + snum(i) + " out of range (" + snum(nv) + " vertices so far)");
          if (uint64_t(i) > max_index) { max_index = uint64_t(i); max_index_line = lr.line(); }
          m.face_indices.push_back(Index(i - 1));
        }
        if (m.face_indices.size() >= kMaxIndex) return too_many(name, "face corners");
      }
      const size_t n = m.face_indices.size() - first;
      if (n < 3) return at_line(name, lr.line(), "face has " + num(n) + " corners, at least 3 needed");
      m.face_offsets.push_back(Index(m.face_indices.size()));
    }
    // vt, vn, vp, g, o, s, l, p, usemtl, mtllib, ... carry nothing nuc uses
  }
  if (first_statement_line && !geometry)
    return at_line(name, first_statement_line, "no 'v' or 'f' statement in the file (not an OBJ file?)");
  if (max_index > m.positions.size())
    return at_line(name, max_index_line,
                   "face index " + num(max_index) + " out of range (" + num(m.positions.size()) + " vertices)");
  out = std::move(m);
  return Status::Ok();
}

// ---- OFF ------------------------------------------------------------------------
/// The OFF header keyword: [ST][C][N][4][n]OFF.
bool is_off_keyword(sv t) {
  if (t.size() < 3 || t.substr(t.size() - 3) != "OFF") return false;
  for (char c : t.substr(0, t.size() - 3))
    if (!(c == 'S' || c == 'T' || c == 'C' || c == 'N' || c == '4' || c == 'n')) return false;
  return true;
}

Status read_off(const char* b, const char* e, const std::string& name, Mesh& out) {
  LineReader lr(b, e);
  sv line, rest, tok;
  auto next_content = [&]() {
    while (lr.next(line)) {
      rest = strip_comment(line);
      if (has_token(rest)) return true;
    }
    return false;
  };
  if (!next_content()) return plain(name, "no OFF header");
  sv peek = rest;
  next_token(peek, tok);
  if (is_off_keyword(tok)) {
    if (tok.find('4') != sv::npos || tok.find('n') != sv::npos)
      return at_line(name, lr.line(), quote(tok) + " (4D / n-dimensional OFF) is not supported", Code::unsupported);
    sv t2;
    sv after = peek;
    if (next_token(after, t2) && ieq(t2, "BINARY"))
      return at_line(name, lr.line(), "binary OFF is not supported", Code::unsupported);
    rest = peek;
    if (!has_token(rest) && !next_content()) return at_line(name, lr.line(), "missing the vertex/face counts line");
  } else {
    long long dummy;
    if (!parse_int(tok, dummy)) return at_line(name, lr.line(), "expected the 'OFF' header, found " + quote(tok));
  }
  long long counts[2];
  const char* what[2] = {"vertex", "face"};
  for (int k = 0; k < 2; ++k) {
    if (!next_token(rest, tok)) return at_line(name, lr.line(), std::string("missing the ") + what[k] + " count");
    if (!parse_int(tok, counts[k]))
      return at_line(name, lr.line(), std::string(what[k]) + " count " + quote(tok) + " is not an integer");
    if (counts[k] < 0) return at_line(name, lr.line(), "negative " + std::string(what[k]) + " count " + snum(counts[k]));
  }
  const uint64_t nv = uint64_t(counts[0]), nf = uint64_t(counts[1]);
  // Reserve no more than the rest of the file can hold (a vertex line takes at least
  // "0 0 0\n", a face line "3 0 0 0\n"), whatever the header claims; a short file then
  // ends in an "unexpected end of file" error.
  const uint64_t left = lr.remaining();
  Mesh m;
  m.positions.reserve(size_t(std::min<uint64_t>(nv, left / 6 + 1)));
  m.face_offsets.reserve(size_t(std::min<uint64_t>(nf, left / 8 + 1)) + 1);
  m.face_indices.reserve(size_t(std::min<uint64_t>(3 * std::min<uint64_t>(nf, left), left / 2 + 1)));
  for (uint64_t i = 0; i < nv; ++i) {
    if (!next_content())
      return at_line(name, lr.line(), "unexpected end of file: " + num(nv) + " vertices declared, " + num(i) + " present");
    if (i >= kMaxIndex) return too_many(name, "vertices");
    double c[3];
    for (int k = 0; k < 3; ++k) {
      if (!next_token(rest, tok))
        return at_line(name, lr.line(), "vertex " + num(i) + " has " + num(k) + " coordinates, 3 needed");
      if (!parse_double(tok, c[k]))
        return at_line(name, lr.line(), "vertex " + num(i) + ": coordinate " + quote(tok) + " is not a number");
    }
    m.positions.emplace_back(c[0], c[1], c[2]);
  }
  for (uint64_t f = 0; f < nf; ++f) {
    if (!next_content())
      return at_line(name, lr.line(), "unexpected end of file: " + num(nf) + " faces declared, " + num(f) + " present");
    long long n;
    next_token(rest, tok);
    if (!parse_int(tok, n)) return at_line(name, lr.line(), "face " + num(f) + ": corner count " + quote(tok) + " is not an integer");
    if (n < 3) return at_line(name, lr.line(), "face " + num(f) + " has " + snum(n) + " corners, at least 3 needed");
    for (long long k = 0; k < n; ++k) {
      long long idx;
      if (!next_token(rest, tok))
        return at_line(name, lr.line(), "face " + num(f) + ": " + snum(n) + " corners declared, " + snum(k) + " present");
      if (!parse_int(tok, idx))
        return at_line(name, lr.line(), "face " + num(f) + ": index " + quote(tok) + " is not an integer");
      if (idx < 0 || uint64_t(idx) >= nv)
        return at_line(name, lr.line(), "face " + num(f) + ": index " + snum(idx) + " out of range (" + num(nv) + " vertices)");
      if (m.face_indices.size() >= kMaxIndex) return too_many(name, "face corners");
      m.face_indices.push_back(Index(idx));
    }
    m.face_offsets.push_back(Index(m.face_indices.size()));  // trailing values (colour) ignored
  }
  out = std::move(m);
  return Status::Ok();
}

// ---- STL ------------------------------------------------------------------------
Status read_stl_ascii(const char* b, const char* e, const std::string& name, bool weld, Mesh& out) {
  TokenReader tr(b, e);
  sv tok;
  Mesh m;
  StlBuilder sb(m, weld);
  auto expect = [&](const char* word) { return tr.next(tok) && ieq(tok, word); };
  if (!expect("solid")) return at_line(name, tr.line(), "ASCII STL must start with 'solid'");
  tr.skip_line();  // the solid's name
  uint64_t facet = 0;
  for (;;) {
    const bool got = tr.next(tok);
    if (!got) return at_line(name, tr.line(), "unexpected end of file (missing 'endsolid')");
    if (ieq(tok, "endsolid")) {
      tr.skip_line();
      if (!tr.next(tok)) break;
      if (!ieq(tok, "solid")) return at_line(name, tr.line(), "expected 'solid' or the end of the file, found " + quote(tok));
      tr.skip_line();
      continue;
    }
    if (!ieq(tok, "facet")) return at_line(name, tr.line(), "expected 'facet' or 'endsolid', found " + quote(tok));
    const std::string fi = "facet " + num(facet) + ": ";
    if (!expect("normal")) return at_line(name, tr.line(), fi + "expected 'normal'");
    for (int k = 0; k < 3; ++k) {
      double d;
      if (!tr.next(tok)) return at_line(name, tr.line(), fi + "unexpected end of file in the normal");
      if (!parse_double(tok, d)) return at_line(name, tr.line(), fi + "normal component " + quote(tok) + " is not a number");
    }
    if (!expect("outer")) return at_line(name, tr.line(), fi + "expected 'outer loop'");
    if (!expect("loop")) return at_line(name, tr.line(), fi + "expected 'outer loop'");
    int corners = 0;
    for (;;) {
      if (!tr.next(tok)) return at_line(name, tr.line(), fi + "unexpected end of file (missing 'endloop')");
      if (ieq(tok, "endloop")) break;
      if (!ieq(tok, "vertex")) return at_line(name, tr.line(), fi + "expected 'vertex' or 'endloop', found " + quote(tok));
      double c[3];
      for (int k = 0; k < 3; ++k) {
        if (!tr.next(tok)) return at_line(name, tr.line(), fi + "unexpected end of file in a vertex");
        if (!parse_double(tok, c[k])) return at_line(name, tr.line(), fi + "vertex coordinate " + quote(tok) + " is not a number");
      }
      if (m.face_indices.size() >= kMaxIndex) return too_many(name, "triangle corners");
      sb.corner(Vec3(c[0], c[1], c[2]));
      ++corners;
    }
    if (corners < 3) return at_line(name, tr.line(), fi + "has " + num(uint64_t(corners)) + " vertices, at least 3 needed");
    if (!expect("endfacet")) return at_line(name, tr.line(), fi + "expected 'endfacet'");
    sb.close_face();
    ++facet;
  }
  out = std::move(m);
  return Status::Ok();
}

Status read_stl_binary(const unsigned char* d, size_t size, const std::string& name, bool weld, Mesh& out) {
  if (size < 84)
    return plain(name, "binary STL too short: " + num(size) + " bytes, the header alone needs 84");
  const uint64_t n = load_uint(d + 80, 4, false);
  const uint64_t need = 84 + 50 * n;
  if (need > size)
    return plain(name, "truncated binary STL: " + num(n) + " triangles declared, " + num((size - 84) / 50) +
                           " present (" + num(need) + " bytes needed, " + num(size) + " in the file)");
  if (need < size)
    return plain(name, "binary STL: " + num(n) + " triangles declared (" + num(need) + " bytes), but the file has " +
                           num(size) + " bytes");
  if (3 * n > kMaxIndex) return too_many(name, "triangle corners");
  Mesh m;
  m.face_indices.reserve(size_t(3 * n));
  m.face_offsets.reserve(size_t(n + 1));
  if (!weld) m.positions.reserve(size_t(3 * n));
  StlBuilder sb(m, weld);
  for (uint64_t t = 0; t < n; ++t) {
    const unsigned char* p = d + 84 + 50 * t + 12;  // skip the stored normal
    for (int k = 0; k < 3; ++k, p += 12)
      sb.corner(Vec3(load_f32(p, false), load_f32(p + 4, false), load_f32(p + 8, false)));
    sb.close_face();
  }
  out = std::move(m);
  return Status::Ok();
}

inline bool stl_binary_size_matches(const unsigned char* d, size_t size) {
  return size >= 84 && 84 + 50 * load_uint(d + 80, 4, false) == uint64_t(size);
}

/// Binary when the size says so (the header may start with anything, even "solid").
/// Otherwise ASCII if the text starts with "solid" or holds no NUL byte; when such a file
/// fails as ASCII but could be a broken binary STL, the message gives both readings.
Status read_stl_auto(const unsigned char* d, size_t size, const std::string& name, bool weld, Mesh& out) {
  if (stl_binary_size_matches(d, size)) return read_stl_binary(d, size, name, weld, out);
  const char* c = reinterpret_cast<const char*>(d);
  size_t i = 0;
  while (i < size && is_space(c[i])) ++i;
  const bool solid = size - i >= 5 && ieq(sv(c + i, 5), "solid");
  const bool has_nul = std::memchr(d, 0, size) != nullptr;
  if (!solid && has_nul) return read_stl_binary(d, size, name, weld, out);
  Status st = read_stl_ascii(c, c + size, name, weld, out);
  if (st || !has_nul || size < 84) return st;
  const Status bin = read_stl_binary(d, size, name, weld, out);
  if (bin) return bin;
  // "name:LINE: msg" and "name: msg" without the repeated name
  const std::string as_text = st.message.substr(std::min(name.size() + 1, st.message.size()));
  const std::string as_binary = bin.message.substr(std::min(name.size() + 2, bin.message.size()));
  return plain(name, "neither ASCII STL (line " + as_text + ") nor binary STL (" + as_binary + ")");
}

// ---- PLY ------------------------------------------------------------------------
enum class PlyType : uint8_t { none, i8, u8, i16, u16, i32, u32, f32, f64 };
inline int ply_size(PlyType t) {
  switch (t) {
    case PlyType::i8: case PlyType::u8: return 1;
    case PlyType::i16: case PlyType::u16: return 2;
    case PlyType::i32: case PlyType::u32: case PlyType::f32: return 4;
    case PlyType::f64: return 8;
    case PlyType::none: break;
  }
  return 0;
}
inline bool ply_is_int(PlyType t) { return t != PlyType::none && t != PlyType::f32 && t != PlyType::f64; }
PlyType ply_type(sv s) {
  if (s == "char" || s == "int8") return PlyType::i8;
  if (s == "uchar" || s == "uint8") return PlyType::u8;
  if (s == "short" || s == "int16") return PlyType::i16;
  if (s == "ushort" || s == "uint16") return PlyType::u16;
  if (s == "int" || s == "int32") return PlyType::i32;
  if (s == "uint" || s == "uint32") return PlyType::u32;
  if (s == "float" || s == "float32") return PlyType::f32;
  if (s == "double" || s == "float64") return PlyType::f64;
  return PlyType::none;
}

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::none;    ///< scalar type, or the item type of a list
  PlyType count = PlyType::none;   ///< list count type; none for a scalar
  bool is_list() const { return count != PlyType::none; }
};
struct PlyElement {
  std::string name;
  uint64_t count = 0;
  std::vector<PlyProperty> props;
};
enum class PlyEncoding { ascii, binary_le, binary_be };

struct PlyHeader {
  PlyEncoding encoding = PlyEncoding::ascii;
  std::vector<PlyElement> elements;
  size_t data_offset = 0;      ///< first byte after the end_header line
  size_t lines = 0;            ///< header lines (ASCII data starts on line lines + 1)
  int vertex = -1, face = -1;  ///< element indices
  int x = -1, y = -1, z = -1;  ///< property indices in the vertex element
  int indices = -1;            ///< property index of the face's vertex list
};

Status parse_ply_header(const char* b, const char* e, const std::string& name, PlyHeader& h) {
  LineReader lr(b, e);
  sv line, rest, tok;
  if (!lr.next(line) || (rest = line, !next_token(rest, tok)) || tok != "ply" || has_token(rest))
    return at_line(name, 1, "not a PLY file (the first line must be 'ply')");
  bool have_format = false, ended = false;
  while (!ended && lr.next(line)) {
    rest = line;
    if (!next_token(rest, tok)) continue;
    const size_t ln = lr.line();
    if (tok == "comment" || tok == "obj_info") continue;
    if (tok == "end_header") { ended = true; break; }
    if (tok == "format") {
      sv enc, ver;
      if (!next_token(rest, enc) || !next_token(rest, ver)) return at_line(name, ln, "format line needs an encoding and a version");
      if (enc == "ascii") h.encoding = PlyEncoding::ascii;
      else if (enc == "binary_little_endian") h.encoding = PlyEncoding::binary_le;
      else if (enc == "binary_big_endian") h.encoding = PlyEncoding::binary_be;
      else return at_line(name, ln, "unknown PLY encoding " + quote(enc));
      have_format = true;
    } else if (tok == "element") {
      sv en, ec;
      long long cnt;
      if (!next_token(rest, en) || !next_token(rest, ec)) return at_line(name, ln, "element line needs a name and a count");
      if (!parse_int(ec, cnt)) return at_line(name, ln, "element count " + quote(ec) + " is not an integer");
      if (cnt < 0) return at_line(name, ln, "negative element count " + snum(cnt));
      PlyElement el;
      el.name = std::string(en);
      el.count = uint64_t(cnt);
      for (const PlyElement& o : h.elements)
        if (o.name == el.name && (el.name == "vertex" || el.name == "face"))
          return at_line(name, ln, "duplicate element " + quote(en));
      h.elements.push_back(std::move(el));
    } else if (tok == "property") {
      if (h.elements.empty()) return at_line(name, ln, "property before any element");
      PlyProperty p;
      sv t1, t2, t3;
      if (!next_token(rest, t1)) return at_line(name, ln, "property line needs a type and a name");
      if (t1 == "list") {
        if (!next_token(rest, t2) || !next_token(rest, t3) || !next_token(rest, tok))
          return at_line(name, ln, "list property needs a count type, an item type and a name");
        p.count = ply_type(t2);
        p.type = ply_type(t3);
        if (p.count == PlyType::none) return at_line(name, ln, "unknown PLY type " + quote(t2));
        if (p.type == PlyType::none) return at_line(name, ln, "unknown PLY type " + quote(t3));
        if (!ply_is_int(p.count)) return at_line(name, ln, "list count type " + quote(t2) + " is not an integer type");
      } else {
        if (!next_token(rest, tok)) return at_line(name, ln, "property line needs a type and a name");
        p.type = ply_type(t1);
        if (p.type == PlyType::none) return at_line(name, ln, "unknown PLY type " + quote(t1));
      }
      p.name = std::string(tok);
      h.elements.back().props.push_back(std::move(p));
    } else {
      return at_line(name, ln, "unknown PLY header line starting with " + quote(tok));
    }
  }
  if (!ended) return at_line(name, lr.line(), "PLY header has no 'end_header' line");
  if (!have_format) return plain(name, "PLY header has no 'format' line");
  h.data_offset = size_t(lr.pos() - b);
  h.lines = lr.line();
  for (size_t i = 0; i < h.elements.size(); ++i) {
    if (h.elements[i].name == "vertex") h.vertex = int(i);
    if (h.elements[i].name == "face") h.face = int(i);
  }
  if (h.vertex < 0) return plain(name, "PLY header has no 'vertex' element");
  const PlyElement& ve = h.elements[size_t(h.vertex)];
  for (size_t i = 0; i < ve.props.size(); ++i) {
    const PlyProperty& p = ve.props[i];
    int* slot = p.name == "x" ? &h.x : p.name == "y" ? &h.y : p.name == "z" ? &h.z : nullptr;
    if (slot && !p.is_list()) *slot = int(i);
  }
  if (h.x < 0 || h.y < 0 || h.z < 0) return plain(name, "PLY 'vertex' element lacks a scalar x, y or z property");
  if (ve.count > kMaxIndex) return too_many(name, "vertices");
  if (h.face >= 0) {
    const PlyElement& fe = h.elements[size_t(h.face)];
    for (size_t i = 0; i < fe.props.size() && h.indices < 0; ++i)
      if (fe.props[i].is_list() && (fe.props[i].name == "vertex_indices" || fe.props[i].name == "vertex_index"))
        h.indices = int(i);
    if (h.indices < 0) return plain(name, "PLY 'face' element has no 'vertex_indices' list");
    if (!ply_is_int(fe.props[size_t(h.indices)].type))
      return plain(name, "PLY face 'vertex_indices' must have an integer item type");
  }
  return Status::Ok();
}

/// Reads PLY records from ASCII tokens.
class PlyAsciiSource {
 public:
  PlyAsciiSource(const char* b, const char* e, size_t first_line, const std::string& name)
      : tr_(b, e, first_line), name_(name) {}
  bool number(PlyType, double& v, std::string& err) {
    if (!tr_.next(tok_)) { err = "unexpected end of file"; return false; }
    if (!parse_double(tok_, v)) { err = quote(tok_) + " is not a number"; return false; }
    return true;
  }
  bool integer(PlyType, long long& v, std::string& err) {
    if (!tr_.next(tok_)) { err = "unexpected end of file"; return false; }
    if (!parse_int(tok_, v)) { err = quote(tok_) + " is not an integer"; return false; }
    return true;
  }
  /// Skips n list items (each must still be a number).
  bool skip(PlyType t, uint64_t n, std::string& err) {
    double d;
    for (uint64_t i = 0; i < n; ++i)
      if (!number(t, d, err)) return false;
    return true;
  }
  /// Upper bound on the records that fit in the rest of the data (each >= `tokens` tokens).
  uint64_t max_records(uint64_t tokens, uint64_t) const { return (tr_.remaining() + 1) / (2 * tokens); }
  Status fail(const std::string& msg) const { return at_line(name_, tr_.line(), msg); }
 private:
  TokenReader tr_;
  sv tok_;
  const std::string& name_;
};

/// Reads PLY records from binary data of either byte order.
class PlyBinarySource {
 public:
  PlyBinarySource(const unsigned char* base, size_t begin, size_t end, bool be, const std::string& name)
      : base_(base), pos_(begin), end_(end), be_(be), name_(name) {}
  bool number(PlyType t, double& v, std::string& err) {
    const int n = ply_size(t);
    if (end_ - pos_ < size_t(n)) { err = "unexpected end of data"; return false; }
    const unsigned char* p = base_ + pos_;
    switch (t) {
      case PlyType::f32: v = load_f32(p, be_); break;
      case PlyType::f64: v = load_f64(p, be_); break;
      default: { long long i = 0; read_int(t, p, i); v = double(i); }
    }
    start_ = pos_;
    pos_ += size_t(n);
    return true;
  }
  bool integer(PlyType t, long long& v, std::string& err) {
    const int n = ply_size(t);
    if (end_ - pos_ < size_t(n)) { err = "unexpected end of data"; return false; }
    read_int(t, base_ + pos_, v);
    start_ = pos_;
    pos_ += size_t(n);
    return true;
  }
  bool skip(PlyType t, uint64_t n, std::string& err) {
    const uint64_t sz = uint64_t(ply_size(t));
    if (n > (end_ - pos_) / sz) {
      err = "list of " + num(n) + " items runs past the end of the data";
      return false;
    }
    pos_ += size_t(n * sz);
    return true;
  }
  uint64_t max_records(uint64_t, uint64_t bytes) const { return (end_ - pos_) / bytes; }
  Status fail(const std::string& msg) const { return at_byte(name_, start_, msg); }
  void mark() { start_ = pos_; }
 private:
  void read_int(PlyType t, const unsigned char* p, long long& v) const {
    const int n = ply_size(t);
    const uint64_t u = load_uint(p, n, be_);
    const bool is_signed = t == PlyType::i8 || t == PlyType::i16 || t == PlyType::i32;
    if (is_signed && (u >> (8 * n - 1))) v = static_cast<long long>(u) - (1LL << (8 * n));
    else v = static_cast<long long>(u);
  }
  const unsigned char* base_;
  size_t pos_, end_, start_ = 0;
  bool be_;
  const std::string& name_;
};

inline void mark(PlyBinarySource& s) { s.mark(); }
inline void mark(PlyAsciiSource&) {}

template <class Source>
Status read_ply_body(Source& src, const PlyHeader& h, const std::string& name, Mesh& m) {
  const uint64_t nv = h.elements[size_t(h.vertex)].count;
  std::string err;
  for (size_t ei = 0; ei < h.elements.size(); ++ei) {
    const PlyElement& el = h.elements[ei];
    if (el.props.empty() || el.count == 0) continue;
    const bool is_vertex = int(ei) == h.vertex, is_face = int(ei) == h.face;
    // the least a record can take: one token per property (ASCII), its bytes (binary)
    uint64_t tokens = 0, bytes = 0;
    for (size_t pi = 0; pi < el.props.size(); ++pi) {
      const PlyProperty& p = el.props[pi];
      const uint64_t items = (is_face && int(pi) == h.indices) ? 3 : 0;
      tokens += 1 + items;
      bytes += uint64_t(ply_size(p.is_list() ? p.count : p.type)) + items * uint64_t(ply_size(p.type));
    }
    // reserve what the header declares only as far as the rest of the data can hold it;
    // a lying header then ends in an "unexpected end" error naming the element
    const uint64_t fit = std::min(el.count, src.max_records(tokens, bytes) + 1);
    if (is_face && el.count > kMaxIndex) return too_many(name, "faces");
    if (is_vertex) m.positions.reserve(size_t(fit));
    if (is_face) {
      m.face_offsets.reserve(size_t(fit) + 1);
      m.face_indices.reserve(size_t(3 * fit));
    }
    for (uint64_t r = 0; r < el.count; ++r) {
      double xyz[3] = {0, 0, 0};
      for (size_t pi = 0; pi < el.props.size(); ++pi) {
        const PlyProperty& p = el.props[pi];
        auto where = [&]() {
          return "'" + el.name + "' " + num(r) + " of " + num(el.count) + ", property '" + p.name + "': ";
        };
        mark(src);
        if (p.is_list()) {
          long long n;
          if (!src.integer(p.count, n, err)) return src.fail(where() + err);
          if (n < 0) return src.fail(where() + "negative list length " + snum(n));
          if (is_face && int(pi) == h.indices) {
            if (n < 3) return src.fail("face " + num(r) + " has " + snum(n) + " corners, at least 3 needed");
            if (uint64_t(n) > kMaxIndex - m.face_indices.size()) {
              if (!src.skip(p.type, uint64_t(n), err)) return src.fail(where() + err);
              return too_many(name, "face corners");
            }
            for (long long k = 0; k < n; ++k) {
              long long idx;
              mark(src);
              if (!src.integer(p.type, idx, err)) return src.fail(where() + err);
              if (idx < 0 || uint64_t(idx) >= nv)
                return src.fail("face " + num(r) + ": index " + snum(idx) + " out of range (" + num(nv) + " vertices)");
              m.face_indices.push_back(Index(idx));
            }
          } else if (!src.skip(p.type, uint64_t(n), err)) {
            return src.fail(where() + err);
          }
        } else {
          double v;
          if (!src.number(p.type, v, err)) return src.fail(where() + err);
          if (is_vertex) {
            if (int(pi) == h.x) xyz[0] = v;
            else if (int(pi) == h.y) xyz[1] = v;
            else if (int(pi) == h.z) xyz[2] = v;
          }
        }
      }
      if (is_vertex) m.positions.emplace_back(xyz[0], xyz[1], xyz[2]);
      if (is_face) m.face_offsets.push_back(Index(m.face_indices.size()));
    }
  }
  return Status::Ok();
}

Status read_ply(const char* b, const char* e, const std::string& name, Mesh& out) {
  PlyHeader h;
  Status st = parse_ply_header(b, e, name, h);
  if (!st) return st;
  Mesh m;
  if (h.encoding == PlyEncoding::ascii) {
    PlyAsciiSource src(b + h.data_offset, e, h.lines + 1, name);
    st = read_ply_body(src, h, name, m);
  } else {
    PlyBinarySource src(reinterpret_cast<const unsigned char*>(b), h.data_offset, size_t(e - b),
                        h.encoding == PlyEncoding::binary_be, name);
    st = read_ply_body(src, h, name, m);
  }
  if (!st) return st;
  out = std::move(m);
  return Status::Ok();
}

// ---- detection --------------------------------------------------------------------
/// First token of the text, skipping blank lines and '#' comments.
sv first_token(const char* b, const char* e) {
  LineReader lr(b, e);
  sv line, tok;
  while (lr.next(line)) {
    sv rest = strip_comment(line);
    if (next_token(rest, tok)) return tok;
  }
  return sv();
}

MeshFormat detect(const unsigned char* d, size_t size) {
  if (size == 0) return MeshFormat::automatic;
  const char* b = reinterpret_cast<const char*>(d);
  const char* e = b + size;
  if (size >= 4 && std::memcmp(b, "ply", 3) == 0 && (b[3] == '\n' || b[3] == '\r')) {
    LineReader lr(b, e);
    sv line, tok, enc;
    while (lr.next(line)) {
      sv rest = line;
      if (next_token(rest, tok) && tok == "format" && next_token(rest, enc)) {
        if (enc == "binary_little_endian") return MeshFormat::ply_binary_le;
        if (enc == "binary_big_endian") return MeshFormat::ply_binary_be;
        break;
      }
      if (tok == "end_header") break;
    }
    return MeshFormat::ply_ascii;
  }
  if (stl_binary_size_matches(d, size)) return MeshFormat::stl_binary;
  const bool has_nul = std::memchr(d, 0, size) != nullptr;
  const sv tok = first_token(b, e);
  if (is_off_keyword(tok)) return MeshFormat::off;
  if (ieq(tok, "solid")) return has_nul ? MeshFormat::stl_binary : MeshFormat::stl_ascii;
  static const char* obj_keywords[] = {"v", "vt", "vn", "vp", "f", "fo", "l", "p", "g", "o", "s",
                                       "usemtl", "mtllib", "cstype", "curv", "surf"};
  for (const char* k : obj_keywords)
    if (tok == k) return MeshFormat::obj;
  // binary data that is no other format: a binary STL with a wrong count is the best guess
  if (has_nul && size >= 80) return MeshFormat::stl_binary;
  return MeshFormat::automatic;
}

Status read_any(const unsigned char* d, size_t size, MeshFormat fmt, const ReadParams& params,
                const std::string& name, Mesh& out) {
  const char* b = reinterpret_cast<const char*>(d);
  const char* e = b + size;
  bool blank = true;
  for (size_t i = 0; i < size && blank; ++i) blank = is_space(b[i]);
  if (blank) return plain(name, size == 0 ? "empty file" : "empty file (only white space)");
  switch (fmt) {
    case MeshFormat::obj: return read_obj(b, e, name, out);
    case MeshFormat::off: return read_off(b, e, name, out);
    case MeshFormat::stl_ascii: return read_stl_ascii(b, e, name, params.weld_stl, out);
    case MeshFormat::stl_binary: return read_stl_binary(d, size, name, params.weld_stl, out);
    case MeshFormat::ply_ascii:
    case MeshFormat::ply_binary_le:
    case MeshFormat::ply_binary_be: return read_ply(b, e, name, out);
    case MeshFormat::automatic: break;
  }
  return plain(name, "unknown mesh format", Code::invalid_argument);
}

// ---- writers ----------------------------------------------------------------------
Status check_writable(const Mesh& m, const WriteParams& p) {
  if (p.precision < 1 || p.precision > 17)
    return error(Code::invalid_argument, "write_mesh: precision " + std::to_string(p.precision) + " outside [1, 17]");
  if (p.vertex_colors && p.vertex_colors->size() != m.positions.size())
    return error(Code::invalid_argument, "write_mesh: " + num(p.vertex_colors->size()) + " vertex colours for " +
                                             num(m.positions.size()) + " vertices");
  if (p.vertex_normals && p.vertex_normals->size() != m.positions.size())
    return error(Code::invalid_argument, "write_mesh: " + num(p.vertex_normals->size()) + " vertex normals for " +
                                             num(m.positions.size()) + " vertices");
  if (m.positions.size() > kMaxIndex) return error(Code::invalid_mesh, "write_mesh: too many vertices");
  const auto& off = m.face_offsets;
  if (off.empty() || off[0] != 0 || size_t(off.back()) != m.face_indices.size())
    return error(Code::invalid_mesh, "write_mesh: face_offsets must start at 0 and end at face_indices.size()");
  const Index nv = Index(m.positions.size());
  for (size_t f = 0; f + 1 < off.size(); ++f) {
    if (off[f + 1] - off[f] < 3)
      return error(Code::invalid_mesh, "write_mesh: face " + num(f) + " has " + snum(off[f + 1] - off[f]) +
                                           " corners, at least 3 needed");
    for (Index k = off[f]; k < off[f + 1]; ++k)
      if (m.face_indices[size_t(k)] < 0 || m.face_indices[size_t(k)] >= nv)
        return error(Code::invalid_mesh, "write_mesh: face " + num(f) + ": index " + snum(m.face_indices[size_t(k)]) +
                                             " out of range (" + snum(nv) + " vertices)");
  }
  return Status::Ok();
}

void put_vec(std::string& s, const NumberWriter& w, const Vec3& v) {
  w.put(s, v.x()); s += ' ';
  w.put(s, v.y()); s += ' ';
  w.put(s, v.z());
}

/// Output size guesses (about 22 characters per number, 8 per index) to avoid regrowth.
size_t text_size_guess(const Mesh& m, size_t numbers_per_vertex, size_t per_corner) {
  return m.positions.size() * (numbers_per_vertex * 22 + 4) + m.face_indices.size() * per_corner +
         size_t(m.num_faces()) * 4 + 256;
}

void write_obj(std::string& s, const Mesh& m, const WriteParams& p) {
  const NumberWriter w(p.precision);
  s.reserve(text_size_guess(m, p.vertex_normals ? 6 : 3, p.vertex_normals ? 16 : 8));
  s += "# written by nuc " NUC_VERSION_STRING "\n";
  for (const Vec3& v : m.positions) { s += "v "; put_vec(s, w, v); s += '\n'; }
  if (p.vertex_normals)
    for (const Vec3& n : *p.vertex_normals) { s += "vn "; put_vec(s, w, n); s += '\n'; }
  for (Index f = 0; f < m.num_faces(); ++f) {
    s += 'f';
    for (Index k = 0; k < m.face_size(f); ++k) {
      const std::string i = std::to_string(m.face_vertex(f, k) + 1);
      s += ' '; s += i;
      if (p.vertex_normals) { s += "//"; s += i; }
    }
    s += '\n';
  }
}

void write_off(std::string& s, const Mesh& m, const WriteParams& p) {
  const NumberWriter w(p.precision);
  s.reserve(text_size_guess(m, 3, 8));
  s += "OFF\n# written by nuc " NUC_VERSION_STRING "\n";
  s += std::to_string(m.num_vertices()) + " " + std::to_string(m.num_faces()) + " 0\n";
  for (const Vec3& v : m.positions) { put_vec(s, w, v); s += '\n'; }
  for (Index f = 0; f < m.num_faces(); ++f) {
    s += std::to_string(m.face_size(f));
    for (Index k = 0; k < m.face_size(f); ++k) { s += ' '; s += std::to_string(m.face_vertex(f, k)); }
    s += '\n';
  }
}

/// Calls fn(a, b, c, unit normal or zero) for the fan triangles of every face.
template <class F>
void for_each_fan_triangle(const Mesh& m, F&& fn) {
  for (Index f = 0; f < m.num_faces(); ++f) {
    const Index* c = m.face_begin(f);
    for (Index k = 1; k + 1 < m.face_size(f); ++k) {
      const Vec3& a = m.positions[size_t(c[0])];
      const Vec3& b = m.positions[size_t(c[k])];
      const Vec3& d = m.positions[size_t(c[k + 1])];
      Vec3 n = (b - a).cross(d - a);
      const double len = n.norm();
      n = (len > 0 && std::isfinite(len)) ? Vec3(n / len) : Vec3::Zero();
      fn(a, b, d, n);
    }
  }
}

void write_stl_ascii(std::string& s, const Mesh& m, const WriteParams& p) {
  const NumberWriter w(p.precision);
  s.reserve((m.face_indices.size() - 2 * size_t(m.num_faces())) * (12 * 22 + 90) + 64);
  s += "solid nuc\n";
  for_each_fan_triangle(m, [&](const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& n) {
    s += "facet normal "; put_vec(s, w, n);
    s += "\n outer loop\n  vertex "; put_vec(s, w, a);
    s += "\n  vertex "; put_vec(s, w, b);
    s += "\n  vertex "; put_vec(s, w, c);
    s += "\n endloop\nendfacet\n";
  });
  s += "endsolid nuc\n";
}

Status write_stl_binary(std::string& s, const Mesh& m) {
  uint64_t n = 0;
  for (Index f = 0; f < m.num_faces(); ++f) n += uint64_t(m.face_size(f) - 2);
  if (n > 0xffffffffULL) return error(Code::unsupported, "write_mesh: " + num(n) + " triangles do not fit in a binary STL");
  // the header must not start with "solid": some readers would take the file for ASCII
  std::string header = "binary STL written by nuc " NUC_VERSION_STRING;
  header.resize(80, ' ');
  s.reserve(84 + 50 * size_t(n));
  s += header;
  store_uint(s, n, 4, false);
  for_each_fan_triangle(m, [&](const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& nn) {
    for (const Vec3* v : {&nn, &a, &b, &c})
      for (int k = 0; k < 3; ++k) store_f32(s, float((*v)[k]), false);
    s.append(2, '\0');
  });
  return Status::Ok();
}

void write_ply(std::string& s, const Mesh& m, const WriteParams& p, PlyEncoding enc) {
  const NumberWriter w(p.precision);
  Index max_face = 0;
  for (Index f = 0; f < m.num_faces(); ++f) max_face = std::max(max_face, m.face_size(f));
  const bool wide_count = max_face > 255;
  s += "ply\nformat ";
  s += enc == PlyEncoding::ascii ? "ascii" : enc == PlyEncoding::binary_le ? "binary_little_endian" : "binary_big_endian";
  s += " 1.0\ncomment written by nuc " NUC_VERSION_STRING "\n";
  s += "element vertex " + std::to_string(m.num_vertices()) + "\n";
  s += "property double x\nproperty double y\nproperty double z\n";
  if (p.vertex_normals) s += "property float nx\nproperty float ny\nproperty float nz\n";
  if (p.vertex_colors) s += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  s += "element face " + std::to_string(m.num_faces()) + "\n";
  s += wide_count ? "property list uint int vertex_indices\n" : "property list uchar int vertex_indices\n";
  s += "end_header\n";
  if (enc == PlyEncoding::ascii) {
    s.reserve(s.size() + text_size_guess(m, 3 + (p.vertex_normals ? 3 : 0) + (p.vertex_colors ? 1 : 0), 8));
    for (size_t i = 0; i < m.positions.size(); ++i) {
      put_vec(s, w, m.positions[i]);
      if (p.vertex_normals)
        for (int k = 0; k < 3; ++k) { s += ' '; w.put_float(s, float((*p.vertex_normals)[i][k])); }
      if (p.vertex_colors)
        for (int k = 0; k < 3; ++k) { s += ' '; s += std::to_string(int((*p.vertex_colors)[i][size_t(k)])); }
      s += '\n';
    }
    for (Index f = 0; f < m.num_faces(); ++f) {
      s += std::to_string(m.face_size(f));
      for (Index k = 0; k < m.face_size(f); ++k) { s += ' '; s += std::to_string(m.face_vertex(f, k)); }
      s += '\n';
    }
    return;
  }
  const bool be = enc == PlyEncoding::binary_be;
  const size_t vbytes = 24 + (p.vertex_normals ? 12 : 0) + (p.vertex_colors ? 3 : 0);
  s.reserve(s.size() + vbytes * m.positions.size() + size_t(m.num_faces()) * (wide_count ? 4 : 1) +
            4 * m.face_indices.size());
  for (size_t i = 0; i < m.positions.size(); ++i) {
    for (int k = 0; k < 3; ++k) store_f64(s, m.positions[i][k], be);
    if (p.vertex_normals)
      for (int k = 0; k < 3; ++k) store_f32(s, float((*p.vertex_normals)[i][k]), be);
    if (p.vertex_colors)
      for (int k = 0; k < 3; ++k) s += char((*p.vertex_colors)[i][size_t(k)]);
  }
  for (Index f = 0; f < m.num_faces(); ++f) {
    store_uint(s, uint64_t(m.face_size(f)), wide_count ? 4 : 1, be);
    for (Index k = 0; k < m.face_size(f); ++k) store_uint(s, uint32_t(m.face_vertex(f, k)), 4, be);
  }
}

std::string errno_text(int e) { return std::generic_category().message(e); }

}  // namespace meshio
}  // namespace detail

const char* mesh_format_name(MeshFormat f) noexcept {
  switch (f) {
    case MeshFormat::automatic: return "automatic";
    case MeshFormat::obj: return "obj";
    case MeshFormat::off: return "off";
    case MeshFormat::stl_ascii: return "stl_ascii";
    case MeshFormat::stl_binary: return "stl_binary";
    case MeshFormat::ply_ascii: return "ply_ascii";
    case MeshFormat::ply_binary_le: return "ply_binary_le";
    case MeshFormat::ply_binary_be: return "ply_binary_be";
  }
  return "unknown";
}

MeshFormat mesh_format_from_path(const std::string& path) {
  const size_t dot = path.find_last_of('.');
  const size_t slash = path.find_last_of("/\\");
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return MeshFormat::automatic;
  const std::string_view ext = std::string_view(path).substr(dot + 1);
  using detail::meshio::ieq;
  if (ieq(ext, "obj")) return MeshFormat::obj;
  if (ieq(ext, "off")) return MeshFormat::off;
  if (ieq(ext, "stl")) return MeshFormat::stl_binary;
  if (ieq(ext, "ply")) return MeshFormat::ply_binary_le;
  return MeshFormat::automatic;
}

MeshFormat detect_mesh_format(const void* data, size_t size) {
  if (!data) return MeshFormat::automatic;
  return detail::meshio::detect(static_cast<const unsigned char*>(data), size);
}

Status read_mesh_from_memory(const void* data, size_t size, Mesh& out, const ReadParams& params, const std::string& name) {
  out.clear();
  if (!data && size > 0) return error(Code::invalid_argument, "read_mesh_from_memory: data is null");
  const unsigned char* d = data ? static_cast<const unsigned char*>(data) : reinterpret_cast<const unsigned char*>("");
  MeshFormat fmt = params.format;
  if (fmt == MeshFormat::automatic) {
    fmt = detail::meshio::detect(d, size);
    if (fmt == MeshFormat::automatic) {
      if (size == 0) return detail::meshio::plain(name, "empty file");
      return detail::meshio::plain(name, "unrecognised mesh format (not OBJ, OFF, STL or PLY)");
    }
    if (fmt == MeshFormat::stl_ascii || fmt == MeshFormat::stl_binary)  // same rule as files
      return detail::meshio::read_stl_auto(d, size, name, params.weld_stl, out);
  }
  return detail::meshio::read_any(d, size, fmt, params, name, out);
}

Status read_mesh(const std::string& path, Mesh& out, const ReadParams& params) {
  out.clear();
  using detail::meshio::errno_text;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return error(Code::io_error, path + ": cannot open: " + errno_text(errno));
  std::string buf;
  if (std::fseek(f, 0, SEEK_END) == 0) {
    // a size hint only: directories and special files report nonsense sizes
    const long n = std::ftell(f);
    if (n > 0) buf.reserve(size_t(std::min<long>(n, 1L << 28)));
    std::fseek(f, 0, SEEK_SET);
  }
  for (;;) {
    const size_t chunk = 1 << 20, old = buf.size();
    buf.resize(old + chunk);
    const size_t got = std::fread(&buf[old], 1, chunk, f);
    buf.resize(old + got);
    if (got < chunk) break;
  }
  const bool failed = std::ferror(f) != 0;
  const int err = errno;
  std::fclose(f);
  if (failed) return error(Code::io_error, path + ": read failed: " + errno_text(err));
  const unsigned char* d = reinterpret_cast<const unsigned char*>(buf.data());
  MeshFormat fmt = params.format;
  if (fmt == MeshFormat::automatic) {
    fmt = mesh_format_from_path(path);
    if (fmt == MeshFormat::stl_binary) {  // the extension says STL; the content says which kind
      if (buf.empty()) return detail::meshio::plain(path, "empty file");
      return detail::meshio::read_stl_auto(d, buf.size(), path, params.weld_stl, out);
    }
    if (fmt == MeshFormat::automatic) {
      ReadParams p = params;
      return read_mesh_from_memory(buf.data(), buf.size(), out, p, path);
    }
  }
  return detail::meshio::read_any(d, buf.size(), fmt, params, path, out);
}

Status write_mesh_to_memory(std::string& out, const Mesh& m, const WriteParams& params) {
  out.clear();
  using namespace detail::meshio;
  Status st = check_writable(m, params);
  if (!st) return st;
  switch (params.format) {
    case MeshFormat::obj: write_obj(out, m, params); break;
    case MeshFormat::off: write_off(out, m, params); break;
    case MeshFormat::stl_ascii: write_stl_ascii(out, m, params); break;
    case MeshFormat::stl_binary: st = write_stl_binary(out, m); break;
    case MeshFormat::ply_ascii: write_ply(out, m, params, PlyEncoding::ascii); break;
    case MeshFormat::ply_binary_le: write_ply(out, m, params, PlyEncoding::binary_le); break;
    case MeshFormat::ply_binary_be: write_ply(out, m, params, PlyEncoding::binary_be); break;
    case MeshFormat::automatic:
      return error(Code::invalid_argument, "write_mesh_to_memory: WriteParams::format must name a format");
  }
  if (!st) out.clear();
  return st;
}

Status write_mesh(const std::string& path, const Mesh& m, const WriteParams& params) {
  WriteParams p = params;
  if (p.format == MeshFormat::automatic) p.format = mesh_format_from_path(path);
  if (p.format == MeshFormat::automatic)
    return error(Code::invalid_argument, "write_mesh: cannot tell the format of '" + path +
                                             "' (use .obj, .off, .stl or .ply, or set WriteParams::format)");
  std::string data;
  Status st = write_mesh_to_memory(data, m, p);
  if (!st) return st;
  using detail::meshio::errno_text;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return error(Code::io_error, path + ": cannot open for writing: " + errno_text(errno));
  const size_t put = data.empty() ? 0 : std::fwrite(data.data(), 1, data.size(), f);
  int err = errno;
  const bool ok_write = put == data.size();
  const bool ok_close = std::fclose(f) == 0;
  if (!ok_close && ok_write) err = errno;
  if (!ok_write || !ok_close) return error(Code::io_error, path + ": write failed: " + errno_text(err));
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
