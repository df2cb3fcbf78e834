/*
 * Invalid calls of mca's C API from C: each must return its result and leave the program
 * running. Prints "ok NAME" per check, "FAIL NAME: ..." for one that does not hold, and
 * exits 0 only when every check held.
 *
 *   bad_calls   (built by scripts/c_example.sh)
 */
#include "mca.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define HORIZON 40
static _Alignas(64) unsigned char workspace[4u << 20];
static McaReal zeros[2 * HORIZON];
static int failures;

static void expect(const char *name, McaResult got, McaResult want) {
    if (got == want) {
        printf("ok %s\n", name);
    } else {
        printf("FAIL %s: %s, expected %s\n", name, mca_result_name(got), mca_result_name(want));
        failures++;
    }
}

static void expect_true(const char *name, int holds) {
    if (holds) {
        printf("ok %s\n", name);
    } else {
        printf("FAIL %s\n", name);
        failures++;
    }
}

static int finite_command(const McaStepOutput *o) {
    for (int ax = 0; ax < 2; ax++)
        for (int u = 0; u < 2; u++)
            if (!isfinite(o->command[ax][u])) return 0;
    return 1;
}

int main(void) {
    const uint32_t fs = MCA_ALGORITHM_FS;
    size_t size = mca_workspace_size(fs, HORIZON);
    expect_true("workspace size known", size > 0 && size <= sizeof workspace);
    expect_true("no solver of horizon 41", mca_workspace_size(fs, 41) == 0);

    McaSettings settings;
    expect("default settings, NULL", mca_default_settings(NULL), MCA_RESULT_NULL_POINTER);
    expect("default settings", mca_default_settings(&settings), MCA_RESULT_OK);
    McaSolverInfo info;
    expect("solver info, NULL", mca_solver_info(fs, HORIZON, NULL), MCA_RESULT_NULL_POINTER);
    expect("solver info, unknown algorithm", mca_solver_info(7, HORIZON, &info),
           MCA_RESULT_UNKNOWN_SOLVER);
    expect("solver at the end", mca_solver_at(mca_solver_count(), &info), MCA_RESULT_OUT_OF_RANGE);

    McaState state = {{{0}}};
    McaReferences refs = {HORIZON, zeros, zeros, zeros};
    McaStepOutput out;

    /* A step on memory that mca_init never wrote. */
    memset(workspace, 0, sizeof workspace);
    expect("step before init", mca_step(workspace, &state, &refs, &out),
           MCA_RESULT_NOT_INITIALIZED);
    expect_true("step before init: zero command, numerical trouble",
                out.command[0][0] == 0.0 && out.status == MCA_STEP_STATUS_NUMERICAL_TROUBLE);
    expect("reset before init", mca_reset(workspace), MCA_RESULT_NOT_INITIALIZED);
    expect("reset, NULL", mca_reset(NULL), MCA_RESULT_NULL_POINTER);

    expect("init, NULL", mca_init(NULL, size, fs, HORIZON, NULL), MCA_RESULT_NULL_POINTER);
    expect("init, too small", mca_init(workspace, size - 1, fs, HORIZON, NULL),
           MCA_RESULT_WORKSPACE_TOO_SMALL);
    expect("init, misaligned", mca_init(workspace + 4, size, fs, HORIZON, NULL),
           MCA_RESULT_WORKSPACE_MISALIGNED);
    expect("init, unknown horizon", mca_init(workspace, size, fs, 41, NULL),
           MCA_RESULT_UNKNOWN_SOLVER);
    McaSettings bad = settings;
    bad.mode = 9;
    expect("init, unknown mode", mca_init(workspace, size, fs, HORIZON, &bad),
           MCA_RESULT_INVALID_SETTINGS);
    bad = settings;
    bad.rounds = 0;
    expect("init, zero rounds", mca_init(workspace, size, fs, HORIZON, &bad),
           MCA_RESULT_INVALID_SETTINGS);
    expect("init", mca_init(workspace, size, fs, HORIZON, &settings), MCA_RESULT_OK);

    expect("step, NULL state", mca_step(workspace, NULL, &refs, &out), MCA_RESULT_NULL_POINTER);
    expect("step, NULL references", mca_step(workspace, &state, NULL, &out),
           MCA_RESULT_NULL_POINTER);
    McaReferences no_array = {HORIZON, zeros, NULL, zeros};
    expect("step, NULL reference array", mca_step(workspace, &state, &no_array, &out),
           MCA_RESULT_NULL_POINTER);
    expect("step, NULL output", mca_step(workspace, &state, &refs, NULL), MCA_RESULT_NULL_POINTER);
    McaReferences short_refs = {HORIZON - 1, zeros, zeros, zeros};
    expect("step, other horizon", mca_step(workspace, &state, &short_refs, &out),
           MCA_RESULT_HORIZON_MISMATCH);

    /* Non-finite input is answered by the solver: a status and a finite, limited command. */
    McaState nan_state = state;
    nan_state.x[1][3] = NAN;
    expect("step, NaN state", mca_step(workspace, &nan_state, &refs, &out), MCA_RESULT_OK);
    expect_true("step, NaN state: numerical trouble, finite command",
                out.status == MCA_STEP_STATUS_NUMERICAL_TROUBLE && finite_command(&out));
    static McaReal inf_refs[2 * HORIZON];
    inf_refs[5] = INFINITY;
    McaReferences bad_refs = {HORIZON, inf_refs, zeros, zeros};
    expect("step, infinite reference", mca_step(workspace, &state, &bad_refs, &out), MCA_RESULT_OK);
    expect_true("step, infinite reference: numerical trouble, finite command",
                out.status == MCA_STEP_STATUS_NUMERICAL_TROUBLE && finite_command(&out));
    expect("step after the faults", mca_step(workspace, &state, &refs, &out), MCA_RESULT_OK);
    expect_true("step after the faults: solved", out.status == MCA_STEP_STATUS_SOLVED);
    expect("reset", mca_reset(workspace), MCA_RESULT_OK);
    expect_true("names", strcmp(mca_result_name(99), "unknown") == 0 &&
                             strcmp(mca_status_name(MCA_STEP_STATUS_SUBOPTIMAL), "suboptimal") == 0);

    printf("%s\n", failures == 0 ? "all checks held" : "some checks failed");
    return failures == 0 ? 0 : 1;
}
