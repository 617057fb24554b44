/* A plain C99 program over nuc_c.h: load a mesh (or build a small bent grid), compute the
 * coverage skeleton, print a summary and write the path as CSV.
 *   cc -std=c99 skeleton.c -lnuc -o skeleton && ./skeleton [mesh.stl] [path.csv]   */
#include "nuc_c.h"

#include <stdio.h>
#include <stdlib.h>

static int fail(const char* what, nuc_status st, const char* message) {
  fprintf(stderr, "skeleton: %s: %s: %s\n", what, nuc_status_string(st), message);
  return 1;
}

int main(int argc, char** argv) {
  nuc_mesh* mesh = NULL;
  nuc_path* path = NULL;
  nuc_topology topo;
  nuc_skeleton_params params;
  nuc_status st;
  double* waypoints = NULL;
  size_t count = 0;
  int rc = 0;

  if (NUC_VERSION_NUMBER != nuc_version_number()) {
    fprintf(stderr, "skeleton: header %d and library %u disagree\n", NUC_VERSION_NUMBER, (unsigned)nuc_version_number());
    return 1;
  }
  if ((st = nuc_mesh_create(&mesh)) != NUC_OK || (st = nuc_path_create(&path)) != NUC_OK)
    return fail("create", st, "");
  if (argc > 1) {
    st = nuc_mesh_load(mesh, argv[1]);
  } else { /* an 8 x 8 grid of quads on z = 0.2 x y */
    enum { N = 8 };
    double xyz[(N + 1) * (N + 1) * 3];
    int32_t quads[N * N * 4];
    int i, j;
    for (j = 0; j <= N; ++j)
      for (i = 0; i <= N; ++i) {
        double* p = xyz + 3 * (j * (N + 1) + i);
        p[0] = i / (double)N; p[1] = j / (double)N; p[2] = 0.2 * p[0] * p[1];
      }
    for (j = 0; j < N; ++j)
      for (i = 0; i < N; ++i) {
        int32_t* q = quads + 4 * (j * N + i);
        q[0] = j * (N + 1) + i; q[1] = q[0] + 1; q[2] = q[1] + N + 1; q[3] = q[0] + N + 1;
      }
    st = nuc_mesh_set(mesh, xyz, (N + 1) * (N + 1), quads, N * N, NULL, 4);
  }
  if (st != NUC_OK) { rc = fail("mesh", st, nuc_mesh_last_error(mesh)); goto done; }

  topo.struct_size = sizeof topo;
  if ((st = nuc_mesh_topology(mesh, &topo)) != NUC_OK) { rc = fail("topology", st, nuc_mesh_last_error(mesh)); goto done; }
  nuc_skeleton_params_default(&params);
  if ((st = nuc_skeleton(mesh, &params, path)) != NUC_OK) { rc = fail("skeleton", st, nuc_mesh_last_error(mesh)); goto done; }

  /* the size query, then the copy */
  st = nuc_path_get_waypoints(path, NULL, 0, &count);
  if (st != NUC_OK && st != NUC_ERROR_BUFFER_TOO_SMALL) { rc = fail("waypoints", st, ""); goto done; }
  waypoints = (double*)malloc((count ? count : 1) * sizeof *waypoints);
  if (!waypoints || (st = nuc_path_get_waypoints(path, waypoints, count, &count)) != NUC_OK) {
    rc = fail("waypoints", st, "");
    goto done;
  }
  printf("nuc %s: %zu faces, %d component(s), genus %d -> %zu waypoints in %zu segment(s), length %.6g\n",
         nuc_version(), nuc_mesh_face_count(mesh), topo.components, topo.genus, count / 6,
         nuc_path_segment_count(path), nuc_path_length(path));
  if (count >= 6)
    printf("first waypoint (%.4f, %.4f, %.4f) normal (%.4f, %.4f, %.4f)\n", waypoints[0], waypoints[1], waypoints[2],
           waypoints[3], waypoints[4], waypoints[5]);
  if (argc > 2 && (st = nuc_path_save_csv(path, argv[2])) != NUC_OK) rc = fail("save", st, nuc_path_last_error(path));

done:
  free(waypoints);
  nuc_path_destroy(path);
  nuc_mesh_destroy(mesh);
  return rc;
}
