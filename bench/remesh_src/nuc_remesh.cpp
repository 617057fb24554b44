// Benchmark helper for bench/remesh (not part of the library or CI).
//   nuc_remesh remesh IN OUT L [ITERATIONS] [FEATURE_DEG]   -> prints "cpu_s faces"
//   nuc_remesh quality REF MESH L [SAMPLES]                -> prints one line of quality figures
//   nuc_remesh stats IN                                     -> prints "faces mean_edge_length area bbox_diagonal"
//   nuc_remesh bound IN [FEATURE_DEG]                       -> prints the smallest sector angle (degrees) at a
//       polyline corner: any output that keeps the corners and polylines has a triangle angle at most this
// CPU time covers remesh() alone (process CPU clock), not reading or writing.
#define NUC_IMPLEMENTATION
#include "nuc.hpp"
#include <cstdio>
#include <cstdlib>
#include <ctime>

static double cpu_now() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

static int die(const std::string& m) { std::fprintf(stderr, "nuc_remesh: %s\n", m.c_str()); return 1; }

int main(int argc, char** argv) {
  if (argc < 3) return die("usage: nuc_remesh remesh|quality|stats ...");
  const std::string cmd = argv[1];
  nuc::Mesh in;
  if (nuc::Status st = nuc::read_mesh(argv[2], in); !st) return die(st.message);
  if (cmd == "stats") {
    const nuc::MeshQuality q = nuc::mesh_quality(in, 0, nullptr, 0);
    const Eigen::AlignedBox3d b = in.bounds();
    std::printf("%d %.9g %.9g %.9g\n", in.num_faces(), q.target_edge_length, in.area(), (b.max() - b.min()).norm());
    return 0;
  }
  if (cmd == "bound") {
    // Sectors: the faces around a corner between two consecutive feature/boundary edges.
    // Every output triangle in a sector has its angle at the corner <= the sector angle.
    const double deg = argc > 3 ? std::atof(argv[3]) : 60;
    const double pi = 3.14159265358979323846;
    const double cf = deg > 0 ? std::cos(deg * pi / 180) : -2;
    nuc::Adjacency adj;
    if (nuc::Status st = nuc::build_adjacency(in, adj); !st) return die(st.message);
    std::vector<nuc::Vec3> fn(size_t(in.num_faces()));
    for (nuc::Index f = 0; f < in.num_faces(); ++f) fn[f] = in.face_area_vector(f).normalized();
    auto feature = [&](nuc::Index h) {
      const nuc::Index o = adj.opposite[h];
      return o == nuc::kNone || fn[adj.face_of[h]].dot(fn[adj.face_of[o]]) < cf;
    };
    std::vector<std::vector<nuc::Index>> out_he(size_t(in.num_vertices())), nb(size_t(in.num_vertices()));
    for (nuc::Index h = 0; h < in.num_halfedges(); ++h) {
      out_he[adj.source(in, h)].push_back(h);
      if (feature(h) && (adj.opposite[h] == nuc::kNone || adj.opposite[h] > h)) {
        nb[adj.source(in, h)].push_back(adj.target(in, h));
        nb[adj.target(in, h)].push_back(adj.source(in, h));
      }
    }
    double best = 180;
    for (nuc::Index v = 0; v < in.num_vertices(); ++v) {
      if (nb[v].empty()) continue;
      bool corner = nb[v].size() != 2;
      if (!corner) {
        const nuc::Vec3 d1 = (in.positions[v] - in.positions[nb[v][0]]).normalized();
        const nuc::Vec3 d2 = (in.positions[nb[v][1]] - in.positions[v]).normalized();
        corner = d1.dot(d2) < 0.5;
      }
      if (!corner) continue;
      // walk each sector from a half-edge whose clockwise neighbour edge is a polyline edge
      for (nuc::Index h0 : out_he[v]) {
        if (!feature(h0)) continue;  // h0 (v -> w) starts a sector on its face's side
        double sum = 0;
        nuc::Index h = h0;
        for (size_t guard = 0; guard <= out_he[v].size(); ++guard) {
          const nuc::Index p = adj.prev(in, h);  // the face's edge into v
          const nuc::Vec3 a = in.positions[adj.target(in, h)] - in.positions[v];
          const nuc::Vec3 b = in.positions[adj.source(in, p)] - in.positions[v];
          sum += std::atan2(a.cross(b).norm(), a.dot(b)) * 180 / pi;
          if (feature(p)) break;
          h = adj.opposite[p];
        }
        best = std::min(best, sum);
      }
    }
    std::printf("%.4f\n", best);
    return 0;
  }
  if (argc < 5) return die("missing arguments");
  const double L = std::atof(argv[4]);
  if (cmd == "remesh") {
    nuc::RemeshParams p;
    p.target_edge_length = L;
    if (argc > 5) p.iterations = std::atoi(argv[5]);
    if (argc > 6) p.feature_angle_deg = std::atof(argv[6]);
    nuc::Mesh out;
    nuc::RemeshReport rep;
    const double t0 = cpu_now();
    const nuc::Status st = nuc::remesh(in, p, out, &rep);
    const double t1 = cpu_now();
    if (!st) return die(st.message);
    if (nuc::Status ws = nuc::write_mesh(argv[3], out); !ws) return die(ws.message);
    std::printf("%.6f %d\n", t1 - t0, out.num_faces());
    std::fprintf(stderr, "nuc: %d faces, %zu splits, %zu collapses, %zu flips, %d lines, %d corners, %d patches\n",
                 rep.output_faces, rep.splits, rep.collapses, rep.flips, rep.polylines, rep.corners, rep.patches);
    return 0;
  }
  if (cmd == "quality") {
    nuc::Mesh m;
    if (nuc::Status st = nuc::read_mesh(argv[3], m); !st) return die(st.message);
    const size_t samples = argc > 5 ? size_t(std::atoll(argv[5])) : 100000;
    const nuc::MeshQuality q = nuc::mesh_quality(m, L, &in, samples);
    // corners of the reference boundary kept? count boundary corners (turn > 60 deg) missing in m
    nuc::Adjacency adj;
    int lost = -1, total = 0;
    if (nuc::build_adjacency(in, adj).ok()) {
      lost = 0;
      std::vector<std::vector<nuc::Index>> nb(size_t(in.num_vertices()));
      for (nuc::Index h = 0; h < in.num_halfedges(); ++h)
        if (adj.opposite[h] == nuc::kNone) {
          nb[adj.source(in, h)].push_back(adj.target(in, h));
          nb[adj.target(in, h)].push_back(adj.source(in, h));
        }
      // exact positions of m, sorted, for lookups
      std::vector<std::array<double, 3>> pos;
      for (const auto& p : m.positions) pos.push_back({p.x(), p.y(), p.z()});
      std::sort(pos.begin(), pos.end());
      for (nuc::Index v = 0; v < in.num_vertices(); ++v) {
        if (nb[v].empty()) continue;
        bool corner = nb[v].size() != 2;
        if (!corner) {
          const nuc::Vec3 d1 = (in.positions[v] - in.positions[nb[v][0]]).normalized();
          const nuc::Vec3 d2 = (in.positions[nb[v][1]] - in.positions[v]).normalized();
          corner = d1.dot(d2) < 0.5;
        }
        if (!corner) continue;
        ++total;
        const std::array<double, 3> key{in.positions[v].x(), in.positions[v].y(), in.positions[v].z()};
        // tolerate float round trips through other tools' writers: nearest output vertex
        double best = 1e300;
        for (const auto& p : m.positions) best = std::min(best, (p - in.positions[v]).norm());
        if (!std::binary_search(pos.begin(), pos.end(), key) && best > 1e-6 * q.bbox_diagonal) ++lost;
      }
    }
    std::printf("faces=%d in_band=%.4f mean=%.4f cv=%.4f min_angle=%.2f below30=%.4f val6=%.4f "
                "h_in_out=%.3e h_out_in=%.3e corners_lost=%d/%d\n",
                q.faces, q.in_band, q.edge_mean, q.edge_cv, q.min_angle_deg, q.below_30, q.valence6,
                q.hausdorff_ref_to_mesh, q.hausdorff_mesh_to_ref, lost, total);
    return 0;
  }
  return die("unknown command " + cmd);
}
