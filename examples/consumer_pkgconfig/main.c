/* C consumer of an installed nuc found through pkg-config (nuc.pc). */
#include <nuc_c.h>

#include <stdio.h>

int main(void) {
  const double xyz[] = {0, 0, 0, 1, 0, 0, 1, 1, 0.2, 0, 1, 0};
  const int32_t quad[] = {0, 1, 2, 3};
  nuc_mesh* mesh = NULL;
  nuc_path* path = NULL;
  nuc_status st;
  int ok;
  if (nuc_version_number() != NUC_VERSION_NUMBER) return 1;
  if (nuc_mesh_create(&mesh) != NUC_OK || nuc_path_create(&path) != NUC_OK) return 1;
  st = nuc_mesh_set(mesh, xyz, 4, quad, 1, NULL, 4);
  if (st == NUC_OK) st = nuc_skeleton(mesh, NULL, path);
  if (st != NUC_OK) fprintf(stderr, "consumer_pkgconfig: %s: %s\n", nuc_status_string(st), nuc_mesh_last_error(mesh));
  ok = st == NUC_OK && nuc_path_waypoint_count(path) == 4;
  printf("consumer_pkgconfig: nuc %s, %zu waypoints\n", nuc_version(), nuc_path_waypoint_count(path));
  nuc_path_destroy(path);
  nuc_mesh_destroy(mesh);
  return ok ? 0 : 1;
}
