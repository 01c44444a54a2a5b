/* A C program outside the project: replays a dataset (ASL/EuRoC layout, io/dataset.hpp)
 * through the installed prenav's C API and prints the solution after every frame.
 *   consumer_c DATASET NAVIGATOR.yaml OUT.txt */
#include <prenav/prenav.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { kWidth = 320, kHeight = 256 };

static void print_solution(FILE* out, const prenav_solution* s, int outcome) {
  fprintf(out, "%.17g %s", s->t_s, prenav_outcome_name(outcome));
  for (int k = 0; k < 3; ++k) fprintf(out, " %.17g", s->p_LW_W_m[k]);
  for (int k = 0; k < 6; ++k) fprintf(out, " %.17g", s->cov_W[7 * k]);
  fprintf(out, "\n");
}

int main(int argc, char** argv) {
  if (argc != 4) {
    fprintf(stderr, "usage: consumer_c DATASET NAVIGATOR.yaml OUT.txt\n");
    return 2;
  }
  char path[4096];
  snprintf(path, sizeof path, "%s/initial_state.yaml", argv[1]);
  prenav_initial_state x0;
  prenav_navigator* nav = NULL;
  if (prenav_read_initial_state(path, &x0) != PRENAV_OK ||
      prenav_create(argv[2], &x0, &nav) != PRENAV_OK) {
    fprintf(stderr, "consumer_c: %s\n", prenav_last_error());
    return 1;
  }
  snprintf(path, sizeof path, "%s/imu0/data.csv", argv[1]);
  FILE* imu = fopen(path, "r");
  snprintf(path, sizeof path, "%s/cam0/data.csv", argv[1]);
  FILE* cam = fopen(path, "r");
  FILE* out = fopen(argv[3], "w");
  if (imu == NULL || cam == NULL || out == NULL) return 1;

  static uint8_t pixels[kHeight][kWidth];
  char line[1024], name[512];
  long long t_image = -1, t_prev = (long long)(x0.t_s * 1e9 + 0.5);
  int accepted = 0;
  /* The first image record (header lines start with '#'). */
  while (fgets(line, sizeof line, cam) &&
         (line[0] == '#' || sscanf(line, "%lld,%511s", &t_image, name) != 2)) {
  }
  /* ---- the flight-software loop: IMU samples in order, a frame when its time comes ---- */
  while (fgets(line, sizeof line, imu)) {
    long long t;
    double w[3], a[3];
    if (line[0] == '#' || sscanf(line, "%lld,%lf,%lf,%lf,%lf,%lf,%lf", &t, &w[0], &w[1], &w[2],
                                 &a[0], &a[1], &a[2]) != 7) {
      continue;
    }
    if (t <= t_prev) continue;
    prenav_imu_sample s;
    s.t_s = (double)t * 1e-9;
    s.dt_s = (double)(t - t_prev) * 1e-9;
    for (int k = 0; k < 3; ++k) {
      s.dtheta_ib_b_rad[k] = w[k] * s.dt_s;
      s.dv_ib_b_m_per_s[k] = a[k] * s.dt_s;
    }
    prenav_feed_imu(nav, &s);
    t_prev = t;
    while (t_image >= 0 && t_image <= t) {
      snprintf(path, sizeof path, "%s/cam0/data/%s", argv[1], name);
      int outcome = PRENAV_OUTCOME_NONE;
      if (prenav_load_frame(path, &pixels[0][0], kWidth, kHeight, kWidth) == PRENAV_OK) {
        prenav_feed_frame(nav, (double)t_image * 1e-9, &pixels[0][0], kWidth, kHeight, kWidth,
                          &outcome);
      }
      prenav_solution sol;
      prenav_get_solution(nav, 1, &sol);
      print_solution(out, &sol, outcome);
      accepted += outcome == PRENAV_OUTCOME_ACCEPTED;
      t_image = -1;
      while (fgets(line, sizeof line, cam) && sscanf(line, "%lld,%511s", &t_image, name) != 2) {
      }
    }
  }
  prenav_destroy(nav);
  fclose(out);
  fclose(cam);
  fclose(imu);
  printf("consumer_c: %d frames accepted\n", accepted);
  return accepted > 0 ? 0 : 1;
}
