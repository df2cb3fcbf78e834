/*
 * The C firmware: mca's C API in f32 on a Cortex-M4F (QEMU mps2-an386), no C library. Runs
 * the step scenario's loop (../demo_loop.h) at N = 25 and N = 40, frequency splitting, from
 * 4.5 s for 300 steps (the onset and 2.5 s of saturated tilt, as the Rust firmware), with the
 * tuning's settings and no work budget, and prints over semihosting:
 *
 *   solver N BYTES            the workspace of each horizon
 *   step N INDEX C0 C1 C2 C3 STATUS WORK   commands as the hexadecimal bits of their floats
 *   done
 *
 * Build and run: scripts/c_firmware.sh.
 */
#include "../demo_loop.h"
#include "semihosting.h"

#include <stdint.h>

#define STEPS 300
#define MAX_HORIZON 40
static _Alignas(8) unsigned char workspace[600u << 10];
static float ref_f[2 * MAX_HORIZON], ref_a[2 * MAX_HORIZON], ref_g[2 * MAX_HORIZON];

/* A line is assembled here, then written at once. */
static char line[160];
static unsigned used;

static void put(const char *s) {
    while (*s && used + 1 < sizeof line) line[used++] = *s++;
}

static void put_unsigned(uint32_t v) {
    char digits[11];
    int n = 0;
    do {
        digits[n++] = (char)('0' + v % 10);
        v /= 10;
    } while (v);
    while (n) {
        char c[2] = {digits[--n], 0};
        put(c);
    }
}

static void put_bits(float v) {
    union {
        float f;
        uint32_t u;
    } b = {v};
    static const char hex[] = "0123456789abcdef";
    for (int shift = 28; shift >= 0; shift -= 4) {
        char c[2] = {hex[(b.u >> shift) & 0xF], 0};
        put(c);
    }
}

static void flush(void) {
    line[used] = 0;
    semihosting_write(line);
    used = 0;
}

static void print_step(void *context, long index, const McaStepOutput *out) {
    put("step ");
    put_unsigned(*(const uint32_t *)context);
    put(" ");
    put_unsigned((uint32_t)index);
    for (int ax = 0; ax < 2; ax++) {
        for (int u = 0; u < 2; u++) {
            put(" ");
            put_bits(out->command[ax][u]);
        }
    }
    put(" ");
    put(mca_status_name(out->status));
    put(" ");
    put_unsigned(out->stats.work);
    put("\n");
    flush();
}

static int run(uint32_t horizon) {
    McaSolverInfo info;
    McaSettings settings;
    if (mca_solver_info(MCA_ALGORITHM_FS, horizon, &info) != MCA_RESULT_OK ||
        mca_default_settings(&settings) != MCA_RESULT_OK) {
        semihosting_write("error: no solver\n");
        return 1;
    }
    put("solver ");
    put_unsigned(horizon);
    put(" ");
    put_unsigned((uint32_t)info.workspace_size);
    put("\n");
    flush();
    /* The full work of every step, as the Rust firmware measures it. */
    settings.work_budget = UINT32_MAX;
    McaResult r = mca_init(workspace, sizeof workspace, MCA_ALGORITHM_FS, horizon, &settings);
    if (r != MCA_RESULT_OK) {
        put("error: mca_init: ");
        put(mca_result_name(r));
        put("\n");
        flush();
        return 1;
    }
    r = demo_run(workspace, horizon, info.dt, STEPS, 4.5f, 1.0f, ref_f, ref_a, ref_g, print_step,
                 &horizon);
    return r == MCA_RESULT_OK ? 0 : 1;
}

int main(void) {
    int failed = run(25) | run(40);
    semihosting_write("done\n");
    return failed;
}
