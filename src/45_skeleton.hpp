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
  /// Depth-first along a direction field (SkeletonParams::direction projected on each
  /// facet): keep going straight while possible, step sideways (towards the field's
  /// normal side, then back) only at the end of a run, reversing the heading. The tree
  /// becomes a snake of long parallel runs, so the walk around it is a boustrophedon of
  /// run pairs: far fewer turns than `paper`.
  aligned = 2,
};
const char* strategy_name(SkeletonStrategy s) noexcept;
/// Parses "paper", "bfs" / "breadth-first", "aligned" / "straight"; false if unknown.
bool parse_strategy(const std::string& name, SkeletonStrategy& out);

struct SkeletonParams {
  SkeletonStrategy strategy = SkeletonStrategy::paper;
  /// Facet holding the first (and last) sub-facet of the first component's segment;
  /// kNone = chosen by Theorem 1 (a boundary facet on open surfaces).
  Index start_facet = kNone;
  /// Optional surface to project waypoints onto (position and normal); nullptr = use
  /// the mesh itself (vertex normals interpolated at the sub-facet centre).
  const Surface* surface = nullptr;
  /// Strategy `aligned`: the run direction (any length; projected on each facet's
  /// plane). Zero = automatic: the mesh's principal axis of largest extent (area-weighted
  /// PCA of face centroids); when the two largest extents agree within 5 %, the
  /// direction in their plane closest to the x axis (so symmetric parts get a stable one).
  Vec3 direction = Vec3::Zero();
  /// Strategy `aligned`: a run direction per facet (size = faces; empty = `direction`
  /// everywhere), e.g. ChartGrid::row_direction, so runs can follow curved rows. The
  /// sideways side of facet f is then n_f x d_f.
  std::vector<Vec3> face_directions;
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
//@@IMPLEMENTATION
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
    case SkeletonStrategy::aligned: return "aligned";
  }
  return "unknown";
}

bool parse_strategy(const std::string& s, SkeletonStrategy& out) {
  if (s == "paper" || s == "dfs") { out = SkeletonStrategy::paper; return true; }
  if (s == "bfs" || s == "breadth-first") { out = SkeletonStrategy::breadth_first; return true; }
  if (s == "aligned" || s == "straight") { out = SkeletonStrategy::aligned; return true; }
  return false;
}

namespace detail {

// Strategy `aligned`: per half-edge h of face f, the unit direction from f's centroid to
// h's midpoint (in f's plane) dotted with the run direction d_f (along) and with the
// side direction e_f = n_f x d_f (side); plus a per-face key for choosing the root.
struct AlignField {
  std::vector<double> along, side, key;
};

inline void principal_axes(const Mesh& m, Vec3& d, Vec3& e) {
  Vec3 mean = Vec3::Zero();
  double wsum = 0;
  std::vector<double> w(size_t(m.num_faces()));
  for (Index f = 0; f < m.num_faces(); ++f) {
    w[f] = m.face_area_vector(f).norm();
    mean += w[f] * m.face_centroid(f);
    wsum += w[f];
  }
  if (!(wsum > 0)) { d = Vec3::UnitX(); e = Vec3::UnitY(); return; }
  mean /= wsum;
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (Index f = 0; f < m.num_faces(); ++f) {
    const Vec3 c = m.face_centroid(f) - mean;
    C += w[f] * c * c.transpose();
  }
  // cyclic Jacobi rotations on the 3x3 covariance (a fixed sequence: deterministic)
  Eigen::Matrix3d A = C / wsum, V = Eigen::Matrix3d::Identity();
  for (int sweep = 0; sweep < 50; ++sweep) {
    const double off = A(0, 1) * A(0, 1) + A(0, 2) * A(0, 2) + A(1, 2) * A(1, 2);
    if (!(off > 1e-30 * (A.diagonal().squaredNorm() + 1e-300))) break;
    for (int p = 0; p < 2; ++p)
      for (int q = p + 1; q < 3; ++q) {
        if (A(p, q) == 0) continue;
        const double theta = 0.5 * (A(q, q) - A(p, p)) / A(p, q);
        const double t = (theta >= 0 ? 1.0 : -1.0) / (std::abs(theta) + std::sqrt(theta * theta + 1));
        const double c = 1 / std::sqrt(t * t + 1), sn = t * c;
        Eigen::Matrix3d J = Eigen::Matrix3d::Identity();
        J(p, p) = c; J(q, q) = c; J(p, q) = sn; J(q, p) = -sn;
        A = J.transpose() * A * J;
        V = V * J;
      }
  }
  int idx[3] = {0, 1, 2};
  std::sort(idx, idx + 3, [&](int a, int b) { return A(a, a) > A(b, b) || (A(a, a) == A(b, b) && a < b); });
  const Vec3 ev(A(idx[2], idx[2]), A(idx[1], idx[1]), A(idx[0], idx[0]));  // ascending
  Vec3 a1 = V.col(idx[0]), a2 = V.col(idx[1]);
  if (ev[1] >= 0.95 * ev[2]) {
    // two similar extents: the direction of their plane closest to x (then y, z)
    const Vec3 nrm = a1.cross(a2).normalized();
    for (const Vec3& ax : {Vec3(Vec3::UnitX()), Vec3(Vec3::UnitY()), Vec3(Vec3::UnitZ())}) {
      const Vec3 p = ax - ax.dot(nrm) * nrm;
      if (p.norm() > 0.3) { a1 = p.normalized(); break; }
    }
    a2 = nrm.cross(a1);
  }
  // a stable sign: the largest component positive
  int k;
  a1.cwiseAbs().maxCoeff(&k);
  if (a1[k] < 0) a1 = -a1;
  a2.cwiseAbs().maxCoeff(&k);
  if (a2[k] < 0) a2 = -a2;
  d = a1;
  e = a2;
}

inline void align_field(const Mesh& m, const Vec3& dir, const std::vector<Vec3>& face_dirs, AlignField& af) {
  Vec3 d, e;
  const bool per_face = Index(face_dirs.size()) == m.num_faces();
  if (dir.squaredNorm() > 0 && finite3(dir)) {
    d = dir.normalized();
    Vec3 a, b;
    principal_axes(m, a, b);
    e = b - b.dot(d) * d;
    if (e.norm() < 1e-6) e = a - a.dot(d) * d;
    if (e.norm() < 1e-6) { int k; d.cwiseAbs().minCoeff(&k); e = Vec3::Zero(); e[k] = 1; e -= e.dot(d) * d; }
    e.normalize();
  } else {
    principal_axes(m, d, e);
  }
  af.along.assign(size_t(m.num_halfedges()), 0);
  af.side.assign(size_t(m.num_halfedges()), 0);
  af.key.assign(size_t(m.num_faces()), 0);
  for (Index f = 0; f < m.num_faces(); ++f) {
    const Vec3 c = m.face_centroid(f);
    Vec3 n = m.face_area_vector(f);
    n = n.norm() > 0 ? Vec3(n.normalized()) : Vec3(Vec3::Zero());
    Vec3 df = d - d.dot(n) * n;
    if (per_face && finite3(face_dirs[f])) {
      const Vec3 g = face_dirs[f] - face_dirs[f].dot(n) * n;
      if (g.norm() > 1e-9 * face_dirs[f].norm()) df = g;
    }
    if (df.norm() < 1e-9) df = e - e.dot(n) * n;  // facet orthogonal to d
    df.normalize();
    const Vec3 ef = per_face || n.cross(df).dot(e) >= 0 ? Vec3(n.cross(df)) : Vec3(-n.cross(df));
    af.key[f] = c.dot(e) + 0.1 * c.dot(d);
    const Index sz = m.face_size(f);
    for (Index i = 0; i < sz; ++i) {
      const Vec3 mid = 0.5 * (m.positions[m.face_vertex(f, i)] + m.positions[m.face_vertex(f, (i + 1) % sz)]);
      Vec3 u = mid - c;
      u -= u.dot(n) * n;
      const double len = u.norm();
      if (len > 0) u /= len;
      af.along[m.face_offsets[f] + i] = u.dot(df);
      af.side[m.face_offsets[f] + i] = u.dot(ef);
    }
  }
}

// Grows a spanning tree of the facets of one component from `root`, never using the
// dual edge through half-edge `banned` (the root's open edge). parent_he[f] = the
// half-edge of f that leads to its parent (kNone for the root). Returns the number of
// facets reached. Linear: each half-edge is looked at a bounded number of times.
inline Index grow_tree(const Mesh& m, const Adjacency& adj, Index root, Index banned, SkeletonStrategy strategy,
                       std::vector<Index>& parent_he, std::vector<Index>& touched, const AlignField* field = nullptr) {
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
  if (strategy == SkeletonStrategy::aligned && field) {
    // Depth first; each facet carries a heading (+1 / -1 along d). Its edges are tried
    // straight ahead first (most aligned with the heading), then sideways (towards +e
    // first), then backwards. A child across a sideways edge reverses the heading, so
    // that runs come back alongside the previous one (a snake).
    const double kStraight = 0.5;  // |cos| above which an edge continues the run (60 deg)
    struct AFrame { Index begin, end, heading; };
    std::vector<AFrame> stack;
    std::vector<Index> cand;
    std::vector<std::pair<double, Index>> order;
    auto push = [&](Index f, Index heading, Index skip) {
      order.clear();
      const Index o = m.face_offsets[f], sz = m.face_size(f);
      for (Index i = 0; i < sz; ++i) {
        const Index h = o + i;
        if (h == skip || !usable(h)) continue;
        const double a = heading * field->along[h];
        // lower key first: straight (by alignment), sideways (+e first), backwards
        const double k = a > kStraight ? -2 - a : (a < -kStraight ? 2 - a : -field->side[h]);
        order.push_back({k, h});
      }
      std::stable_sort(order.begin(), order.end(), [](const std::pair<double, Index>& x, const std::pair<double, Index>& y) {
        return x.first < y.first;
      });
      const Index b = Index(cand.size());
      // the stack pops from the back: store in reverse
      for (size_t i = order.size(); i-- > 0;) cand.push_back(order[i].second);
      stack.push_back({b, Index(cand.size()), heading});
    };
    push(root, 1, kNone);
    while (!stack.empty()) {
      AFrame& fr = stack.back();
      if (fr.end == fr.begin) { cand.resize(size_t(fr.begin)); stack.pop_back(); continue; }
      const Index h = cand[size_t(--fr.end)];
      const Index heading = fr.heading;
      const Index o = adj.opposite[h], g = adj.face_of[o];
      if (parent_he[g] != kNone - 1) continue;
      parent_he[g] = o;
      touched.push_back(g);
      ++reached;
      const double a = field->along[h];
      const Index child_heading = a > kStraight ? 1 : (a < -kStraight ? -1 : -heading);
      push(g, child_heading, o);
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
  if (!params.face_directions.empty() && Index(params.face_directions.size()) != nf)
    return error(Code::invalid_argument, "skeleton: face_directions has " + std::to_string(params.face_directions.size()) +
                                             " entries for " + std::to_string(nf) + " faces");
  const Topology topo = compute_topology(m, adj);
  detail::AlignField field;
  if (params.strategy == SkeletonStrategy::aligned) detail::align_field(m, params.direction, params.face_directions, field);
  const std::vector<Vec3> vn = params.surface ? std::vector<Vec3>() : vertex_normals(m);
  // component order: the pinned start's component first, then by lowest facet index
  std::vector<Index> comp_root(size_t(topo.components), kNone), comp_size(size_t(topo.components), 0);
  std::vector<Index> comp_boundary_he(size_t(topo.components), kNone);
  const bool keyed = params.strategy == SkeletonStrategy::aligned;
  for (Index f = 0; f < nf; ++f) {
    const Index c = topo.face_component[f];
    ++comp_size[c];
    // strategy aligned: the root is the facet of lowest key (a corner of the runs)
    if (comp_root[c] == kNone || (keyed && field.key[f] < field.key[comp_root[c]])) comp_root[c] = f;
    const bool better = comp_boundary_he[c] == kNone ||
                        (keyed && field.key[f] < field.key[adj.face_of[comp_boundary_he[c]]]);
    if (better)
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
      if (detail::grow_tree(m, adj, f, h, params.strategy, parent_he, touched, keyed ? &field : nullptr) == comp_size[c]) {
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
    // Each frame caches its facet's barycentre and mean vertex normal: every sub-facet
    // centre (and normal) is b/4 + v_k/8 + v_{k+1}/2 + v_{k+2}/8 of them.
    struct Frame { Index f, s, t; Vec3 b, nb; };
    std::vector<Frame> stack;
    auto make_frame = [&](Index f, Index s) {
      Frame fr{f, s, 0, m.face_centroid(f), Vec3::Zero()};
      if (!params.surface) {
        for (Index i = 0; i < m.face_size(f); ++i) fr.nb += vn[m.face_vertex(f, i)];
        fr.nb /= double(m.face_size(f));
      }
      return fr;
    };
    const Index root_start = open - m.face_offsets[root];  // q_s..q_{s-1}: spoke s is never crossed
    stack.push_back(make_frame(root, root_start));
    while (!stack.empty()) {
      Frame& fr = stack.back();
      const Index n = m.face_size(fr.f);
      if (fr.t == n) { stack.pop_back(); continue; }
      const Index k = (fr.s + fr.t) % n;
      const Index base = m.face_offsets[fr.f];
      if (fr.t > 0) {
        // crossing spoke k between q_{k-1} and q_k: a child behind edge e_k?
        const Index o = adj.opposite[base + k];
        if (o != kNone && parent_he[adj.face_of[o]] == o) {
          const Index g = adj.face_of[o];
          parent_he[g] = kNone - 2;  // mark as visited so we do not descend twice
          stack.push_back(make_frame(g, o - m.face_offsets[g]));  // invalidates fr
          continue;
        }
      }
      const Index a = m.face_indices[base + k], b = m.face_indices[base + (k + 1) % n],
                  d = m.face_indices[base + (k + 2) % n];
      Waypoint w;
      w.facet = fr.f;
      w.corner = k;
      w.position = 0.25 * fr.b + 0.125 * m.positions[a] + 0.5 * m.positions[b] + 0.125 * m.positions[d];
      if (params.surface) {
        const SurfacePoint sp = params.surface->closest_point(w.position);
        w.position = sp.position;
        w.normal = sp.normal;
      } else {
        const Vec3 nrm = 0.25 * fr.nb + 0.125 * vn[a] + 0.5 * vn[b] + 0.125 * vn[d];
        const double len = nrm.norm();
        w.normal = len > 0 ? Vec3(nrm / len) : Vec3(m.face_area_vector(fr.f).normalized());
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
