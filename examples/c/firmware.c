/* A minimal bare-metal image over the C ABI: a mesh from arrays and its skeleton. tools/cross.sh
 * links it for a Cortex-M7 with newlib (nano.specs, nosys.specs) to report what the C ABI
 * costs in flash when only these calls are used (--gc-sections drops the rest). */
#include "nuc_c.h"
int main(void) {
  static const double xyz[] = {0, 0, 0, 1, 0, 0, 1, 1, 0.2, 0, 1, 0};
  static const int32_t quad[] = {0, 1, 2, 3};
  nuc_mesh* mesh = 0;
  nuc_path* path = 0;
  int ok;
  if (nuc_mesh_create(&mesh) != NUC_OK || nuc_path_create(&path) != NUC_OK) return 1;
  ok = nuc_mesh_set(mesh, xyz, 4, quad, 1, 0, 4) == NUC_OK && nuc_skeleton(mesh, 0, path) == NUC_OK &&
       nuc_path_waypoint_count(path) == 4;
  nuc_path_destroy(path);
  nuc_mesh_destroy(mesh);
  return ok ? 0 : 1;
}
