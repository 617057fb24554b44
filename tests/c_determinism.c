/* Prints every floating-point result of a fixed pipeline over the C ABI as exact hex
 * (%a) digests, one line per stage, so that two builds (x86-64 and aarch64 under qemu,
 * tools/cross.sh) can be compared bit for bit with cmp.
 *   c_determinism SADDLE.stl > out.txt                                              */
#include "nuc_c.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int failures = 0;

/* FNV-1a over the bytes of n doubles, written as little-endian 64-bit integers so the
 * digest does not depend on the host's byte order. */
static unsigned long long digest(const double* v, size_t n) {
  unsigned long long h = 1469598103934665603ULL;
  size_t i;
  int b;
  for (i = 0; i < n; ++i) {
    unsigned long long bits;
    memcpy(&bits, &v[i], sizeof bits);
    for (b = 0; b < 8; ++b) {
      h ^= (bits >> (8 * b)) & 0xffu;
      h *= 1099511628211ULL;
    }
  }
  return h;
}

static void report_path(const char* stage, nuc_path* path) {
  size_t n = 0;
  double* w;
  nuc_path_get_waypoints(path, NULL, 0, &n);
  w = (double*)malloc((n ? n : 1) * sizeof *w);
  if (!w || nuc_path_get_waypoints(path, w, n, &n) != NUC_OK) {
    printf("%s: cannot read the path\n", stage);
    ++failures;
    free(w);
    return;
  }
  printf("%s: %zu waypoints, digest %016llx, length %a", stage, n / 6, digest(w, n), nuc_path_length(path));
  if (n >= 6) printf(", last (%a %a %a)", w[n - 6], w[n - 5], w[n - 4]);
  printf("\n");
  free(w);
}

static int check(const char* what, nuc_status st, const char* msg) {
  if (st == NUC_OK) return 1;
  printf("%s: %s: %s\n", what, nuc_status_string(st), msg);
  ++failures;
  return 0;
}

int main(int argc, char** argv) {
  nuc_mesh* mesh = NULL;
  nuc_mesh* sub = NULL;
  nuc_path* path = NULL;
  nuc_skeleton_params sp;
  double area = 0, box[6];
  if (argc < 2) {
    fprintf(stderr, "usage: c_determinism MESH\n");
    return 2;
  }
  nuc_mesh_create(&mesh);
  nuc_mesh_create(&sub);
  nuc_path_create(&path);
  if (check("load", nuc_mesh_load(mesh, argv[1]), nuc_mesh_last_error(mesh))) {
    if (check("area", nuc_mesh_area_bounds(mesh, &area, box), nuc_mesh_last_error(mesh)))
      printf("mesh: area %a, bounds %a %a %a %a %a %a\n", area, box[0], box[1], box[2], box[3], box[4], box[5]);
    nuc_skeleton_params_default(&sp);
    if (check("skeleton", nuc_skeleton(mesh, &sp, path), nuc_mesh_last_error(mesh))) report_path("skeleton paper", path);
    sp.strategy = NUC_STRATEGY_BREADTH_FIRST;
    if (check("skeleton", nuc_skeleton(mesh, &sp, path), nuc_mesh_last_error(mesh))) report_path("skeleton bfs", path);
    if (check("subdivide", nuc_subdivide(mesh, sub), nuc_mesh_last_error(mesh)) &&
        check("area", nuc_mesh_area_bounds(sub, &area, box), nuc_mesh_last_error(sub)))
      printf("subdivided: %zu faces, area %a\n", nuc_mesh_face_count(sub), area);
  }
  nuc_path_destroy(path);
  nuc_mesh_destroy(sub);
  nuc_mesh_destroy(mesh);
  printf("%d failed\n", failures);
  return failures ? 1 : 0;
}
