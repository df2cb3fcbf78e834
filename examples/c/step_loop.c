/*
 * The paper's step scenario in closed loop through mca's C API on a host (demo_loop.h: the
 * loop of the Rust runtime's `demo::run`, the same arithmetic in the same order).
 *
 *   step_loop ALGORITHM HORIZON STEPS T0 SCALE
 *
 * prints one line per solver of the build ("solver ALG N BYTES ALIGN"), then per step
 * "step INDEX C0 C1 C2 C3 STATUS WORK" with the four commands (longitudinal j, j_ang, lateral
 * j, j_ang) as the hexadecimal bits of their doubles, and "done" at the end. Exit status 0
 * when every call returned MCA_RESULT_OK.
 *
 * Build: scripts/c_example.sh (cc -std=c11 -ffp-contract=off ... libmca_capi.a).
 */
#include "demo_loop.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The workspace lives in static memory: no heap. 8 MiB holds every horizon the default
 * tuning generates (N = 150 in f64 is the largest). */
#define WORKSPACE_BYTES (8u << 20)
static _Alignas(64) unsigned char workspace[WORKSPACE_BYTES];

/* Output buffer for stdout, so that printing allocates nothing either. */
static char out_buffer[1 << 16];

#define MAX_HORIZON 1024
static McaReal ref_f[2 * MAX_HORIZON], ref_a[2 * MAX_HORIZON], ref_g[2 * MAX_HORIZON];

static uint64_t bits(double v) {
    uint64_t b;
    memcpy(&b, &v, sizeof b);
    return b;
}

static int check(McaResult r, const char *what) {
    if (r != MCA_RESULT_OK) {
        fprintf(stderr, "step_loop: %s: %s\n", what, mca_result_name(r));
        return 0;
    }
    return 1;
}

static void print_step(void *context, long index, const McaStepOutput *out) {
    (void)context;
    printf("step %ld %016llx %016llx %016llx %016llx %s %u\n", index,
           (unsigned long long)bits(out->command[0][0]),
           (unsigned long long)bits(out->command[0][1]),
           (unsigned long long)bits(out->command[1][0]),
           (unsigned long long)bits(out->command[1][1]), mca_status_name(out->status),
           out->stats.work);
}

int main(int argc, char **argv) {
    setvbuf(stdout, out_buffer, _IOFBF, sizeof out_buffer);
    if (argc != 6) {
        fprintf(stderr, "usage: step_loop fs|benchmark HORIZON STEPS T0 SCALE\n");
        return 2;
    }
    uint32_t algorithm = strcmp(argv[1], "fs") == 0 ? MCA_ALGORITHM_FS : MCA_ALGORITHM_BENCHMARK;
    size_t horizon = (size_t)strtoul(argv[2], NULL, 10);
    long steps = strtol(argv[3], NULL, 10);
    double t0 = strtod(argv[4], NULL), scale = strtod(argv[5], NULL);
    if (horizon == 0 || horizon > MAX_HORIZON || steps < 0) {
        fprintf(stderr, "step_loop: horizon or steps out of range\n");
        return 2;
    }

    for (size_t i = 0; i < mca_solver_count(); i++) {
        McaSolverInfo s;
        if (!check(mca_solver_at(i, &s), "mca_solver_at")) return 1;
        printf("solver %s %zu %zu %zu\n", s.algorithm == MCA_ALGORITHM_FS ? "fs" : "benchmark",
               s.horizon, s.workspace_size, s.workspace_align);
    }

    /* [embed] The embedding: the solver's layout, settings from the tuning, init into our
     * memory, then one mca_step per sample. */
    McaSolverInfo info;
    if (!check(mca_solver_info(algorithm, horizon, &info), "mca_solver_info")) return 1;
    if (info.workspace_size > sizeof workspace) {
        fprintf(stderr, "step_loop: workspace of %zu bytes needed\n", info.workspace_size);
        return 1;
    }
    McaSettings settings;
    if (!check(mca_default_settings(&settings), "mca_default_settings")) return 1;
    if (!check(mca_init(workspace, sizeof workspace, algorithm, horizon, &settings), "mca_init"))
        return 1;
    /* [/embed] */
    McaResult r = demo_run(workspace, horizon, info.dt, steps, t0, scale, ref_f, ref_a, ref_g,
                           print_step, NULL);
    printf("done\n");
    return check(r, "mca_step") ? 0 : 1;
}
