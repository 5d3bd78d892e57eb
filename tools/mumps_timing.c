/* Profiling aid for the benchmark (README, Benchmarks): an LD_PRELOAD wrapper of MUMPS's
 * dmumps_c that times the analysis, factorisation and solve calls Ipopt makes and prints
 * their totals at exit, with MUMPS's own statistics per analysis and factorisation
 * (ordering used, factor entries, largest front, delayed pivots, flops).
 * Not part of the build or the library.
 *
 *   gcc -O2 -shared -fPIC -o /tmp/mumps_timing.so tools/mumps_timing.c -ldl
 *   LD_PRELOAD=/tmp/mumps_timing.so target/release/examples/solve_instance FILE.json --warm
 *
 * MUMPS_TIMING_QUIET=1 prints the totals only; MUMPS_TIMING_ICNTL="12=2,6=5" overrides
 * ICNTL entries (1-based, as in the MUMPS manual) before each analysis and factorisation,
 * for trying controls that Ipopt 3.11 does not expose as options. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dmumps_c.h"

static void (*real_dmumps_c)(DMUMPS_STRUC_C *) = 0;
static double total_ms[4];
static long calls[4];

static double now_ms(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

static void override_icntl(DMUMPS_STRUC_C *id) {
  const char *spec = getenv("MUMPS_TIMING_ICNTL");
  if (!spec) return;
  char buf[256];
  strncpy(buf, spec, sizeof buf - 1);
  buf[sizeof buf - 1] = 0;
  for (char *tok = strtok(buf, ","); tok; tok = strtok(0, ",")) {
    int i, v;
    if (sscanf(tok, "%d=%d", &i, &v) == 2 && i >= 1 && i <= 60) id->icntl[i - 1] = v;
  }
}

__attribute__((destructor)) static void report(void) {
  fprintf(stderr,
          "MUMPS analysis %ld calls %.1f ms, factorisation %ld calls %.1f ms, "
          "solve %ld calls %.1f ms\n",
          calls[1], total_ms[1], calls[2], total_ms[2], calls[3], total_ms[3]);
}

void dmumps_c(DMUMPS_STRUC_C *id) {
  if (!real_dmumps_c) real_dmumps_c = (void (*)(DMUMPS_STRUC_C *))dlsym(RTLD_NEXT, "dmumps_c");
  int job = id->job;
  if (job == 1 || job == 2) override_icntl(id);
  double t0 = now_ms();
  real_dmumps_c(id);
  if (job >= 1 && job <= 3) {
    total_ms[job] += now_ms() - t0;
    calls[job]++;
  }
  if (getenv("MUMPS_TIMING_QUIET")) return;
  /* INFOG(7) ordering, INFOG(20) estimated factor entries, RINFOG(1) estimated flops;
   * INFOG(9) factor entries, INFOG(11) largest front, INFOG(13) delayed pivots,
   * RINFOG(3) flops of the factorisation. */
  if (job == 1)
    fprintf(stderr, "analysis n=%d ordering=%d est_entries=%d est_flops=%.3g\n", id->n,
            id->infog[6], id->infog[19], id->rinfog[0]);
  if (job == 2)
    fprintf(stderr, "factorisation n=%d entries=%d max_front=%d delayed=%d flops=%.3g\n",
            id->n, id->infog[8], id->infog[10], id->infog[12], id->rinfog[2]);
}
