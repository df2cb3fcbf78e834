/*
 * The paper's step scenario in closed loop through mca's C API: the generated MPC solver,
 * the references (the step of 0.8 m/s² on both axes from 5 s to 13 s, split by a first-order
 * low-pass at 0.5 Hz, previewed N samples ahead) and the platform's own model (exact triple
 * integrators). It is the loop of the Rust runtime's `demo::run`, written in C with the same
 * arithmetic in the same order, so that the commands can be compared bit for bit.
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
#include "mca.h"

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

static const double PI = 3.14159265358979323846;

/* The scaled step reference at time t. */
static double step_reference(double t, double scale) {
    return (t >= 5.0 && t < 13.0) ? scale * 0.8 : 0.0;
}

/* sin by its Taylor series to x^9, as the runtime's demo. */
static double sin_series(double x) {
    double x2 = x * x;
    return x * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0))));
}

/* tan by the sin and cos series. */
static double tan_series(double x) {
    double x2 = x * x;
    double c = 1.0 - x2 / 2.0 * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0));
    return sin_series(x) / c;
}

/* First-order low-pass, bilinear and pre-warped: y = b0 (x + x_prev) - a1 y_prev. */
typedef struct {
    double x_prev, y_prev;
} LowPass;

static double low_pass(LowPass *s, double b0, double a1, double x) {
    double y = b0 * (x + s->x_prev) - a1 * s->y_prev;
    s->x_prev = x;
    s->y_prev = y;
    return y;
}

/* One sample of a triple integrator [p, v, a] with jerk j over dt. */
static void integrate(double x[3], double j, double dt) {
    double a01 = dt, a02 = dt * dt / 2.0, a12 = dt;
    double b0 = dt * dt * dt / 6.0, b1 = dt * dt / 2.0, b2 = dt;
    double p = 1.0 * x[0] + a01 * x[1] + a02 * x[2] + b0 * j;
    double v = 1.0 * x[1] + a12 * x[2] + b1 * j;
    double a = 1.0 * x[2] + b2 * j;
    x[0] = p;
    x[1] = v;
    x[2] = a;
}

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

    /* The embedding: the solver's layout, settings from the tuning, init into our memory. */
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

    const double dt = info.dt;
    const double w = PI * 0.5 * dt; /* pi * cut-off (0.5 Hz) * dt */
    const double kk = tan_series(w);
    const double b0 = kk / (1.0 + kk), a1 = (kk - 1.0) / (kk + 1.0);
    McaState state = {{{0}}};
    LowPass lp = {0.0, 0.0};
    McaReferences refs = {horizon, ref_f, ref_a, ref_g};
    int ok = 1;
    for (long i = 0; i < steps; i++) {
        /* Preview k = 1..N from the present filter state. */
        LowPass ahead = lp;
        for (size_t k = 0; k < horizon; k++) {
            double f = step_reference(t0 + dt * (double)(i + (long)k + 1), scale);
            double g = low_pass(&ahead, b0, a1, f);
            for (size_t ax = 0; ax < 2; ax++) {
                ref_f[ax * horizon + k] = f;
                ref_g[ax * horizon + k] = g;
                ref_a[ax * horizon + k] = f - g;
            }
        }
        McaStepOutput out;
        ok &= check(mca_step(workspace, &state, &refs, &out), "mca_step");
        printf("step %ld %016llx %016llx %016llx %016llx %s %u\n", i,
               (unsigned long long)bits(out.command[0][0]),
               (unsigned long long)bits(out.command[0][1]),
               (unsigned long long)bits(out.command[1][0]),
               (unsigned long long)bits(out.command[1][1]), mca_status_name(out.status),
               out.stats.work);
        for (size_t ax = 0; ax < 2; ax++) {
            integrate(&state.x[ax][0], out.command[ax][0], dt);
            integrate(&state.x[ax][3], out.command[ax][1], dt);
        }
        (void)low_pass(&lp, b0, a1, step_reference(t0 + dt * (double)(i + 1), scale));
    }
    printf("done\n");
    return ok ? 0 : 1;
}
