/* harness.c: closed-loop step-latency harness for a generated itasc-dsl controller.
 *
 * Build (benchmarks/run.py does this), against DIR/lib<name>.so:
 *   gcc -std=c99 -O2 -DCTL_HEADER='"name.h"' -DCTL_NAME=name -DCTL_UNAME=NAME -I DIR \
 *       benchmarks/harness.c -L DIR -lname -Wl,-rpath,DIR -lm -ldl -o harness
 *
 * Usage: harness MODE STEPS WARMUP DT OUTFILE q0_1 ... q0_NQ p_1 ... p_NP
 *   MODE step : time every <name>_step call of a closed loop q += dt * qdot
 *   MODE data : the same loop, and also time <name>_data (the CasADi QP-data function)
 *               alone at every q of the loop (step timed separately)
 *   MODE malloc : the step loop, reporting the calls the LD_PRELOAD counter
 *               (malloc_count.so) saw during the timed steps
 *   MODE loop : the step loop timed as a whole (one clock reading before the timed steps,
 *               one after): what the same loop costs in Python through <name>_rollout
 * OUTFILE receives one line per timed step: "step_ns data_ns phase status".
 * stdout: one line of JSON with the first timed step's qdot and the summary counts.
 * The workspace is a static buffer; the loop allocates nothing. */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifndef CTL_HEADER
#error "define CTL_HEADER, CTL_NAME and CTL_UNAME"
#endif
#include CTL_HEADER

#define CAT2(a, b) a##b
#define CAT(a, b) CAT2(a, b)
#define FN(suffix) CAT(CTL_NAME, suffix)
#define UP(suffix) CAT(CTL_UNAME, suffix)
#define NQ UP(_NQ)

/* the CasADi-generated data function (exported by lib<name>.so, not in the header) */
typedef long long int cg_int;
int FN(_data)(const double **arg, double **res, cg_int *iw, double *w, int mem);
int FN(_data_work)(cg_int *sz_arg, cg_int *sz_res, cg_int *sz_iw, cg_int *sz_w);

static double work_buf[1 << 21]; /* 16 MiB, double-aligned */
static double cg_w[1 << 20];
static cg_int cg_iw[1 << 16];
static double data_out[1 << 20];

static long long now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (long long)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

int main(int argc, char **argv) {
    double q[NQ], qdot[NQ], qdot0[NQ], pv[UP(_NP) + 1], yv[UP(_NY) + 1];
    const double *arg[8];
    double *res[16];
    double tau, dt;
    long steps, warmup, k;
    int i, mode, status, counts[16];
    long long *t_step, *t_data;
    int *ph, *st;
    cg_int sz_arg, sz_res, sz_iw, sz_w;
    long (*mc_get)(int) = 0;
    void (*mc_reset)(void) = 0;
    long mc_before[4] = {0, 0, 0, 0}, mc_after[4] = {0, 0, 0, 0}, mc_setup[4] = {0, 0, 0, 0};
    FILE *out;

    if (argc != 6 + NQ + UP(_NP)) {
        fprintf(stderr, "usage: %s step|data|malloc STEPS WARMUP DT OUTFILE q0 x %d p x %d\n", argv[0], NQ, UP(_NP));
        return 2;
    }
    mode = !strcmp(argv[1], "data") ? 1 : !strcmp(argv[1], "malloc") ? 2
         : !strcmp(argv[1], "loop") ? 3 : 0;
    steps = atol(argv[2]);
    warmup = atol(argv[3]);
    dt = atof(argv[4]);
    for (i = 0; i < NQ; ++i) q[i] = atof(argv[6 + i]);
    for (i = 0; i < UP(_NP); ++i) pv[i] = atof(argv[6 + NQ + i]);
    if (FN(_work_size)() > sizeof(work_buf)) {
        fprintf(stderr, "work buffer too small\n");
        return 2;
    }
    FN(_data_work)(&sz_arg, &sz_res, &sz_iw, &sz_w);
    if (sz_w > (cg_int)(sizeof(cg_w) / sizeof(double)) || sz_iw > (cg_int)(sizeof(cg_iw) / sizeof(cg_int))) {
        fprintf(stderr, "casadi scratch too small\n");
        return 2;
    }
    /* all buffers are allocated before the loop */
    t_step = calloc((size_t)steps, sizeof(*t_step));
    t_data = calloc((size_t)steps, sizeof(*t_data));
    ph = calloc((size_t)steps, sizeof(*ph));
    st = calloc((size_t)steps, sizeof(*st));
    if (!t_step || !t_data || !ph || !st) return 2;
    memset(counts, 0, sizeof(counts));
    if (mode == 2) {
        *(void **)(&mc_get) = dlsym(RTLD_DEFAULT, "malloc_count_get");
        *(void **)(&mc_reset) = dlsym(RTLD_DEFAULT, "malloc_count_reset");
        if (!mc_get || !mc_reset) {
            fprintf(stderr, "malloc mode needs LD_PRELOAD=malloc_count.so\n");
            return 2;
        }
    }
    /* data outputs: At, lb, ub, w, lo, hi, y, cond laid out one after another (sizes from
     * the header are not all exposed; 1<<20 doubles is far more than any of them) */
    {
        size_t off = 0, chunk = (1 << 20) / 8;
        for (i = 0; i < 8; ++i, off += chunk) res[i] = data_out + off;
    }

    FN(_init)(work_buf);
    if (mode == 3) {
        long long l0 = 0, l1;
        for (k = 0; k < warmup + steps; ++k) {
            if (k == warmup) l0 = now_ns();
            status = FN(_step)(work_buf, (double)k * dt, q, pv, qdot, yv);
            counts[status & 15]++;
            for (i = 0; i < NQ; ++i) q[i] += dt * qdot[i];
        }
        l1 = now_ns();
        printf("{\"nq\": %d, \"loop_ns\": %lld, \"steps\": %ld, \"status_counts\": [", NQ,
               l1 - l0, steps);
        for (i = 0; i < 8; ++i) printf("%s%d", i ? ", " : "", counts[i]);
        printf("]}\n");
        return 0;
    }
    for (k = 0; k < warmup + steps; ++k) {
        const double t = (double)k * dt;
        long long t0, t1;
        long j = k - warmup;
        if (mode == 2 && j == 0) {
            /* what the counter saw before the timed loop (the harness's own callocs):
             * shows that it does count */
            for (i = 0; i < 4; ++i) mc_setup[i] = mc_get(i);
            mc_reset();
            for (i = 0; i < 4; ++i) mc_before[i] = mc_get(i);
        }
        t0 = now_ns();
        status = FN(_step)(work_buf, t, q, pv, qdot, yv);
        t1 = now_ns();
        if (j >= 0) {
            t_step[j] = t1 - t0;
            ph[j] = FN(_phase)(work_buf);
            st[j] = status;
            counts[status & 15]++;
            if (j == 0) memcpy(qdot0, qdot, sizeof(qdot));
        }
        if (mode == 1 && j >= 0) {
            tau = t - FN(_phase_start)(work_buf);
            arg[0] = q;
            arg[1] = pv;
            arg[2] = &tau;
            arg[3] = yv; /* y0 of relative targets (if the function takes it): any value
                          * of the right size serves for timing */
            t0 = now_ns();
            FN(_data)(arg, res, cg_iw, cg_w, 0);
            t1 = now_ns();
            t_data[j] = t1 - t0;
        }
        for (i = 0; i < NQ; ++i) q[i] += dt * qdot[i];
    }
    if (mode == 2)
        for (i = 0; i < 4; ++i) mc_after[i] = mc_get(i);

    out = fopen(argv[5], "w");
    if (!out) return 2;
    for (k = 0; k < steps; ++k) fprintf(out, "%lld %lld %d %d\n", t_step[k], t_data[k], ph[k], st[k]);
    fclose(out);
    printf("{\"nq\": %d, \"work_size\": %lu, \"qdot0\": [", NQ, (unsigned long)FN(_work_size)());
    for (i = 0; i < NQ; ++i) printf("%s%.17g", i ? ", " : "", qdot0[i]);
    printf("], \"q_final\": [");
    for (i = 0; i < NQ; ++i) printf("%s%.17g", i ? ", " : "", q[i]);
    printf("], \"status_counts\": [");
    for (i = 0; i < 8; ++i) printf("%s%d", i ? ", " : "", counts[i]);
    printf("], \"malloc\": %ld, \"calloc\": %ld, \"realloc\": %ld, \"free\": %ld",
           mc_after[0] - mc_before[0], mc_after[1] - mc_before[1], mc_after[2] - mc_before[2],
           mc_after[3] - mc_before[3]);
    printf(", \"setup_calls\": [%ld, %ld, %ld, %ld]}\n", mc_setup[0], mc_setup[1], mc_setup[2],
           mc_setup[3]);
    return 0;
}
