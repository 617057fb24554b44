// Peer for bench/remesh: CGAL 5.5 Polygon_mesh_processing::isotropic_remeshing.
//   cgal_remesh IN OUT L ITERATIONS SHARP_DEG      (SHARP_DEG 0: border edges constrained only)
// Prints "cpu_s faces". CPU time covers constraint detection and remeshing (not I/O).
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Polygon_mesh_processing/remesh.h>
#include <CGAL/Polygon_mesh_processing/detect_features.h>
#include <CGAL/Polygon_mesh_processing/triangulate_faces.h>
#include <CGAL/Polygon_mesh_processing/IO/polygon_mesh_io.h>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>

typedef CGAL::Exact_predicates_inexact_constructions_kernel K;
typedef CGAL::Surface_mesh<K::Point_3> SM;
namespace PMP = CGAL::Polygon_mesh_processing;

static double cpu_now() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

int main(int argc, char** argv) {
  if (argc < 6) { std::fprintf(stderr, "usage: cgal_remesh IN OUT L ITERATIONS SHARP_DEG\n"); return 2; }
  SM m;
  if (!PMP::IO::read_polygon_mesh(argv[1], m) || is_empty(m)) { std::fprintf(stderr, "cgal_remesh: cannot read %s\n", argv[1]); return 1; }
  if (!CGAL::is_triangle_mesh(m)) PMP::triangulate_faces(m);
  const double L = std::atof(argv[3]);
  const unsigned iters = unsigned(std::atoi(argv[4]));
  const double deg = std::atof(argv[5]);
  const double t0 = cpu_now();
  auto ecm = m.add_property_map<SM::Edge_index, bool>("e:constrained", false).first;
  for (SM::Edge_index e : edges(m))
    if (is_border(e, m)) ecm[e] = true;
  if (deg > 0) PMP::detect_sharp_edges(m, deg, ecm);
  PMP::isotropic_remeshing(faces(m), L, m, PMP::parameters::number_of_iterations(iters).edge_is_constrained_map(ecm));
  const double t1 = cpu_now();
  m.collect_garbage();
  std::ofstream os(argv[2]);
  os.precision(17);
  if (!CGAL::IO::write_OFF(os, m)) { std::fprintf(stderr, "cgal_remesh: cannot write %s\n", argv[2]); return 1; }
  std::printf("%.6f %zu\n", t1 - t0, size_t(num_faces(m)));
  return 0;
}
