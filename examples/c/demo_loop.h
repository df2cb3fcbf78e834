/*
 * The paper's step scenario in closed loop through mca's C API, in McaReal (double, or float
 * with MCA_F32): the references (a step of 0.8 m/s² on both axes from 5 s to 13 s, split by a
 * first-order low-pass at 0.5 Hz, previewed N samples ahead) and the platform's own model
 * (exact triple integrators). It is the loop of the Rust runtime's `demo::run`, with the same
 * arithmetic in the same order, so that the commands can be compared bit for bit; compile
 * with -ffp-contract=off. Header-only: the host program and the firmware include it.
 */
#ifndef DEMO_LOOP_H
#define DEMO_LOOP_H

#include "mca.h"

typedef McaReal real;

/* The scaled step reference at time t. */
static real demo_reference(real t, real scale) {
    return (t >= (real)5.0 && t < (real)13.0) ? scale * (real)0.8 : (real)0.0;
}

/* sin by its Taylor series to x^9, as the runtime's demo. */
static real demo_sin(real x) {
    real x2 = x * x;
    return x * ((real)1.0 - x2 / (real)6.0 *
                                ((real)1.0 - x2 / (real)20.0 *
                                                 ((real)1.0 - x2 / (real)42.0 *
                                                                  ((real)1.0 - x2 / (real)72.0))));
}

/* tan by the sin and cos series. */
static real demo_tan(real x) {
    real x2 = x * x;
    real c = (real)1.0 - x2 / (real)2.0 * ((real)1.0 - x2 / (real)12.0 * ((real)1.0 - x2 / (real)30.0));
    return demo_sin(x) / c;
}

/* First-order low-pass, bilinear and pre-warped: y = b0 (x + x_prev) - a1 y_prev. */
typedef struct {
    real x_prev, y_prev;
} demo_low_pass;

static real demo_filter(demo_low_pass *s, real b0, real a1, real x) {
    real y = b0 * (x + s->x_prev) - a1 * s->y_prev;
    s->x_prev = x;
    s->y_prev = y;
    return y;
}

/* One sample of a triple integrator [p, v, a] with jerk j over dt. */
static void demo_integrate(real x[3], real j, real dt) {
    real a02 = dt * dt / (real)2.0;
    real b0 = dt * dt * dt / (real)6.0, b1 = dt * dt / (real)2.0;
    real p = (real)1.0 * x[0] + dt * x[1] + a02 * x[2] + b0 * j;
    real v = (real)1.0 * x[1] + dt * x[2] + b1 * j;
    real a = (real)1.0 * x[2] + dt * j;
    x[0] = p;
    x[1] = v;
    x[2] = a;
}

/* Called after every step with its index and output. */
typedef void (*demo_report)(void *context, long index, const McaStepOutput *out);

/* Runs `steps` steps from t0 on an initialised workspace of `horizon`, with sample time dt;
 * ref_f, ref_a, ref_g hold 2 * horizon values each. Returns the first result that is not
 * MCA_RESULT_OK (the loop goes on with the command mca_step wrote), else MCA_RESULT_OK. */
static McaResult demo_run(void *workspace, size_t horizon, real dt, long steps, real t0,
                          real scale, real *ref_f, real *ref_a, real *ref_g, demo_report report,
                          void *context) {
    const real w = (real)3.14159265358979323846 * (real)0.5 * dt; /* pi * cut-off * dt */
    const real kk = demo_tan(w);
    const real b0 = kk / ((real)1.0 + kk), a1 = (kk - (real)1.0) / (kk + (real)1.0);
    McaState state = {{{0}}};
    demo_low_pass lp = {(real)0.0, (real)0.0};
    McaReferences refs = {horizon, ref_f, ref_a, ref_g};
    McaResult first = MCA_RESULT_OK;
    for (long i = 0; i < steps; i++) {
        /* Preview k = 1..N from the present filter state. */
        demo_low_pass ahead = lp;
        for (size_t k = 0; k < horizon; k++) {
            real f = demo_reference(t0 + dt * (real)(i + (long)k + 1), scale);
            real g = demo_filter(&ahead, b0, a1, f);
            for (size_t ax = 0; ax < 2; ax++) {
                ref_f[ax * horizon + k] = f;
                ref_g[ax * horizon + k] = g;
                ref_a[ax * horizon + k] = f - g;
            }
        }
        /* [step] One sample: the measured state and the previewed references in, the command,
         * its status and what the step did out. */
        McaStepOutput out;
        McaResult r = mca_step(workspace, &state, &refs, &out);
        /* [/step] */
        if (r != MCA_RESULT_OK && first == MCA_RESULT_OK) first = r;
        report(context, i, &out);
        for (size_t ax = 0; ax < 2; ax++) {
            demo_integrate(&state.x[ax][0], out.command[ax][0], dt);
            demo_integrate(&state.x[ax][3], out.command[ax][1], dt);
        }
        (void)demo_filter(&lp, b0, a1, demo_reference(t0 + dt * (real)(i + 1), scale));
    }
    return first;
}

#endif
