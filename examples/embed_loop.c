/* embed_loop.c: a fixed-rate loop around a generated itasc-dsl controller.
 *
 * Build against a controller compiled into DIR (itascc compile SPEC -o DIR):
 *   make -C examples CTL_DIR=DIR CTL_NAME=name
 * or by hand:
 *   gcc -std=c99 -Wall -Wextra -Werror -O2 -DCTL_HEADER='"name.h"' -DCTL_NAME=name -DCTL_UNAME=NAME \
 *       -I DIR examples/embed_loop.c -L DIR -lname -Wl,-rpath,DIR -lm -o embed_loop
 *
 * It moves q by qdot (no physics) at 1 kHz for 1000 steps and prints a summary: final
 * phase, status counts, max |qdot|.  q has NQ entries, qdot NV (they differ for floating
 * and mobile bases, ball joints and locked joints): _integrate moves q the right way for
 * all of them (explicit Euler q + dt qdot where NV = NQ).  The workspace is a static
 * buffer: nothing is allocated in the loop. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#ifndef CTL_HEADER
#error "define CTL_HEADER (e.g. -DCTL_HEADER='\"arm3.h\"') and CTL_NAME"
#endif
#include CTL_HEADER

#define CAT2(a, b) a##b
#define CAT(a, b) CAT2(a, b)
#define FN(suffix) CAT(CTL_NAME, suffix)
#define UP(suffix) CAT(CTL_UNAME, suffix)

static double work_buf[1 << 20]; /* 8 MiB, double-aligned; checked against work_size() */

int main(void) {
    double q[UP(_NQ)], qdot[UP(_NV)];
    const double dt = 1e-3;
    int counts[16], i, k, status;
    double vmax = 0.0;
    memset(counts, 0, sizeof(counts));
    if (FN(_work_size)() > sizeof(work_buf)) {
        fprintf(stderr, "work buffer too small: need %lu bytes\n", (unsigned long)FN(_work_size)());
        return 2;
    }
    FN(_init)(work_buf);
    for (i = 0; i < UP(_NQ); ++i) q[i] = 0.1 * (double)(i % 3);
    for (k = 0; k < 1000; ++k) {
        status = FN(_step)(work_buf, k * dt, q, NULL, qdot, NULL);
        counts[status & 15]++;
        for (i = 0; i < UP(_NV); ++i) {
            if (!isfinite(qdot[i])) {
                fprintf(stderr, "non-finite qdot at step %d\n", k);
                return 1;
            }
            if (fabs(qdot[i]) > vmax) vmax = fabs(qdot[i]);
        }
        FN(_integrate)(q, qdot, dt, q);
    }
    printf("steps 1000 phase %d max_abs_qdot %.6g", FN(_phase)(work_buf), vmax);
    for (i = 0; i < 8; ++i) printf(" %s=%d", FN(_status_name)(i), counts[i]);
    printf("\nq_final");
    for (i = 0; i < UP(_NQ); ++i) printf(" %.6g", q[i]);
    printf("\n");
    return 0;
}
