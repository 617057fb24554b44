// nuc info MESH: counts, topology and every validation problem of a mesh file.
#include "commands.hpp"

namespace cli {
int cmd_info(const Args& args) {
  if (wants_help(args) || args.size() != 1) {
    std::fprintf(wants_help(args) ? stdout : stderr,
                 "usage: nuc info MESH\n"
                 "  Prints vertices, faces, components, boundary loops, Euler characteristic, genus\n"
                 "  and validation problems of MESH (.obj .off .stl .ply). Exit 1 if it is invalid.\n");
    return wants_help(args) ? 0 : 2;
  }
  nuc::Mesh mesh;
  if (nuc::Status st = nuc::read_mesh(args[0], mesh); !st) return fail("info", st.message);
  std::printf("file:        %s\nvertices:    %d\nfaces:       %d\n", args[0].c_str(), mesh.num_vertices(), mesh.num_faces());
  nuc::Index sizes[3] = {0, 0, 0};
  for (nuc::Index f = 0; f < mesh.num_faces(); ++f) ++sizes[std::min<nuc::Index>(std::max<nuc::Index>(mesh.face_size(f), 3), 5) - 3];
  std::printf("face sizes:  %d triangles, %d quads, %d larger\n", sizes[0], sizes[1], sizes[2]);
  const nuc::ValidationReport rep = nuc::validate(mesh);
  if (rep.ok()) {
    nuc::Adjacency adj;
    nuc::build_adjacency(mesh, adj);
    const nuc::Topology t = nuc::compute_topology(mesh, adj);
    const Eigen::AlignedBox3d b = mesh.bounds();
    std::printf("edges:       %d\ncomponents:  %d\nboundary loops: %d\nEuler characteristic: %d\ngenus:       %d\n",
                t.edges, t.components, t.boundary_loops, t.euler_characteristic, t.genus);
    if (t.isolated_vertices) std::printf("isolated vertices: %d\n", t.isolated_vertices);
    std::printf("area:        %.6g\nbounds:      [%.6g %.6g %.6g] - [%.6g %.6g %.6g] (diagonal %.6g)\n", mesh.area(),
                b.min().x(), b.min().y(), b.min().z(), b.max().x(), b.max().y(), b.max().z(), b.diagonal().norm());
    std::printf("problems:    none\n");
    return 0;
  }
  std::printf("problems:    %zu\n", rep.total);
  for (const auto& p : rep.problems) {
    // most messages do not name their kind; some already start with it
    const std::string kind = nuc::problem_kind_name(p.kind);
    if (p.message.compare(0, kind.size(), kind) == 0) std::printf("  %s\n", p.message.c_str());
    else std::printf("  %s: %s\n", kind.c_str(), p.message.c_str());
  }
  if (rep.total > rep.problems.size()) std::printf("  ... and %zu more\n", rep.total - rep.problems.size());
  return 1;
}
}  // namespace cli
