/* ---- problem constants and tables ---- */
#define PINCH_GRASP_NR 33
#define PINCH_GRASP_NR1 33
#define PINCH_GRASP_NL1 2
#define PINCH_GRASP_NC 3
#define PINCH_GRASP_NC1 3
#define PINCH_GRASP_NY1 21
#define PINCH_GRASP_NVMAX 29
#define PINCH_GRASP_MAXK 14
#define PINCH_GRASP_SZ_ARG 5
#define PINCH_GRASP_SZ_RES 8
#define PINCH_GRASP_SZ_IW 1
#define PINCH_GRASP_SZ_W 230
#define PINCH_GRASP_ITER_CAP 358
#define PINCH_GRASP_USES_Y0 1
#define PINCH_GRASP_NU 0
#define PINCH_GRASP_USES_MOTION 0
#define PINCH_GRASP_ARG_MOTION 4
#define PINCH_GRASP_USES_MONITORS 0
#define PINCH_GRASP_ARG_MON 4
#define PINCH_GRASP_NMON 0
#define PINCH_GRASP_NMON1 1
#define PINCH_GRASP_USES_WQ 0
#define PINCH_GRASP_USES_TIME 0
#define PINCH_GRASP_OUT_ARG_TAU 2
#define PINCH_GRASP_NT 37
#define PINCH_GRASP_ARG_T 4
#define PINCH_GRASP_EPS 1e-06
#define PINCH_GRASP_RELAX_TOL 1e-05
#define PINCH_GRASP_STEP_DAMPING 1.0
#define PINCH_GRASP_STEP_H_MAX 1.0
#define PINCH_GRASP_WQ_MIN 1e-06
#define PINCH_GRASP_WQ_MAX 1000000.0
/* the tunable values (gains, targets, band bounds, limits): the values part */
#if defined(__GNUC__)
__attribute__((visibility("hidden")))
#endif
extern const double pinch_grasp_tunable[PINCH_GRASP_NT];
static const double pinch_grasp_p_default[7] = {
    0.55, 0.2, 0.15, 1.0, 0.0, 0.0, 0.0
};
static const double pinch_grasp_sw[PINCH_GRASP_NV] = {
    1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0,
    1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0
};
static const double pinch_grasp_isw[PINCH_GRASP_NV] = {
    1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0,
    1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0
};
static const double pinch_grasp_q_accept_lo[PINCH_GRASP_NQ] = {
    -9.250285307179587, -8.377585307179586, -9.250285307179587, -8.377585307179586, -9.250285307179587, -8.377585307179586, -9.250285307179587, -7.853985307179586,
    -7.941285307179586, -7.853985307179586, -7.853985307179586, -7.941285307179586, -7.853985307179586, -7.941285307179586, -7.853985307179586
};
static const double pinch_grasp_q_accept_hi[PINCH_GRASP_NQ] = {
    9.250285307179587, 8.377585307179586, 9.250285307179587, 8.377585307179586, 9.250285307179587, 8.377585307179586, 9.250285307179587, 7.853985307179586,
    7.941285307179586, 7.853985307179586, 7.853985307179586, 7.941285307179586, 7.853985307179586, 7.941285307179586, 7.853985307179586
};
static const int pinch_grasp_nrows[4][2] = {{13, 1}, {13, 1}, {13, 0}, {14, 0}};
static const int pinch_grasp_rows[4][2][14] = {
  {{0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 0}, {29, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0}},
  {{0, 1, 2, 3, 4, 13, 14, 15, 16, 17, 18, 19, 20, 0}, {29, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0}},
  {{0, 1, 2, 3, 4, 21, 22, 23, 24, 25, 26, 27, 28, 0}, {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0}},
  {{1, 2, 3, 21, 22, 23, 24, 25, 26, 27, 28, 30, 31, 32}, {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0}}
};
static const double pinch_grasp_level_eps[4][2] = {{
    1e-06, 1.0
}, {
    1e-06, 1.0
}, {
    1e-06, 1e-06
}, {
    1e-06, 1e-06
}};
static const int pinch_grasp_row_constraint[33] = {
    0, 1, 2, 3, 4, 5, 5, 5,
    5, 5, 5, 5, 5, 6, 6, 6,
    6, 6, 6, 6, 6, 7, 7, 7,
    7, 7, 7, 7, 7, 8, 9, 10,
    11
};
static const int pinch_grasp_row_curved[33] = {
    1, 1, 1, 1, 1, 0, 0, 0,
    0, 0, 0, 0, 0, 0, 0, 0,
    0, 0, 0, 0, 0, 0, 0, 0,
    0, 0, 0, 0, 0, 1, 1, 1,
    1
};
static const int pinch_grasp_row_joint[33] = {
    -1, -1, -1, -1, -1, 8, 9, 11,
    12, 13, 14, 7, 10, 8, 9, 11,
    12, 13, 14, 7, 10, 8, 9, 11,
    12, 13, 14, 7, 10, -1, -1, -1,
    -1
};
static const int pinch_grasp_ntrans[4] = {1, 1, 1, 0};
static const int pinch_grasp_trans[4][1][2] = {
  {{1, 0}},
  {{2, 1}},
  {{3, 2}},
  {{0, 0}}
};
static const int pinch_grasp_finish[4] = {
    -1, -1, -1, -1
};
static const int pinch_grasp_monitor_cond[1] = {
    0
};

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC push_options
#pragma GCC optimize ("O3")
#endif
/* ---- the QP cascade kernel (codegen/kernel.c.in) ------------------------------------
 * One text for every controller: the sizes come at run time in itasc_rt_t, which the
 * controller's step fills with pointers into its work buffer (codegen/step.c.in), so
 * that the build compiles this part once and links the same object into every library
 * (docs/abi.md, "Building"). In a single-translation-unit build (a user compiling
 * <name>.c alone) its functions are static, like the rest of the controller.
 *
 * The formulation is docs/abi.md, "The QP cascade". Everything runs in scaled joint
 * velocities u = sqrt(Wq) qdot, so that the final stage's cost qdot' Wq qdot is |u|^2.
 * Rows pinned as equalities by the levels solved so far are eliminated: u = up + N z,
 * where the columns rE..n-1 of the orthonormal Q span their null space N and up (in the
 * span of the columns 0..rE-1) satisfies them. Each stage is then a least-distance
 * problem for DAQP in z (and the level's slacks) after a diagonal change of variables
 * (min |zeta|^2, H = I): DAQP needs no factorisation and no memory of its own, its
 * workspace points into the caller's buffer, set up again at every solve (the buffer may
 * be moved between calls). Eliminating the equalities (instead of handing DAQP thin bands
 * or dependent equality rows) keeps every QP non-degenerate in them. */

#if !defined(ITASC_PART) || ITASC_PART == 3 || ITASC_PART == 4
#ifndef ITASC_RT_KERNEL_DECLARED
#define ITASC_RT_KERNEL_DECLARED

#include <math.h>
#include <string.h>
#include <daqp/api.h>
#include <daqp/daqp.h>

/* the formulation's constants (itasc_dsl/symbolic/problem.py; the manifest's `solver`) */
#define ITASC_RT_FIX_TOL 1e-09
#define ITASC_RT_PRIMAL_TOL 1e-09
#define ITASC_RT_MET_TOL 1e-07
#define ITASC_RT_RETRY_TOL 1e-07
#define ITASC_RT_DEP_TOL 1e-10
#define ITASC_RT_ZERO_TOL 1e-11
#define ITASC_RT_BIG 1e+20

#if defined(ITASC_PART)
#define ITASC_RT_FN __attribute__((visibility("hidden")))
#else
#define ITASC_RT_FN static
#endif

/* One step's cascade: the problem's sizes and tables, the QP data, and the scratch, all
 * in the caller's work buffer (sizes in comments: n = NQ, nr = NR, nv = NVMAX, ng = n +
 * nr). Filled by the controller at every step (the buffer may have moved). */
typedef struct itasc_rt_s {
    int n;                /* QP velocity dimension (joints) */
    int nl;               /* priority levels */
    int maxk;             /* row stride of rows[] */
    int iter_cap;         /* DAQP's iteration cap and the fallback's */
    const int *nrows;     /* [nl] active rows of each level in the current phase */
    const int *rows;      /* [nl][maxk] their indices */
    const double *at;     /* [nr][n] A transposed: row r of A at at + r n */
    const double *lb, *ub, *wr; /* [nr] row bounds and weights */
    const double *lo, *hi;      /* [n] hard bounds on qdot */
    const int *row_joint; /* [nr] the joint of a joint row (A constant, one nonzero), or < 0 */
    double *slack, *vrow; /* [nr] each row's slack and A qdot at its level's solution */
    int *pin_ineq;        /* [nr] met by its level: an inequality in the levels below */
    int *bstate;          /* [nr] side a band row ended on at its last solve (-1, 0, 1),
                           * the fast path's first guess at the next step */
    int *jpin;            /* [n] joint fixed by a pinned joint row (or equal bounds) */
    double *x;            /* [n] qdot of the last stage solved */
    const double *sw, *isw; /* [n] sqrt of the joint weights, and their inverses */
    double *Q;            /* [n][n] orthonormal; columns 0..rE-1 span the pinned rows */
    double *up, *u;       /* [n] */
    double *ha, *hb, *hv; /* [n] scratch */
    int *hidx;            /* [n] nonzeros of a Householder vector */
    int *iscr;            /* [n] scratch */
    double *M;            /* [ng][nv] one QP's constraint rows in zeta */
    double *dupper, *dlower; /* [ng] */
    int *sense;           /* [ng] */
    double *zeta, *xold;  /* [nv] */
    double *lam, *lam_star, *D, *xldl, *zldl; /* [nv + 1] */
    int *WS;              /* [nv + 1] */
    double *L;            /* [(nv + 1) (nv + 2) / 2] */
    double *qw, *lw;      /* [nv][nv] polishing and the primal fallback */
    double *bw, *zr, *dz; /* [nv] */
    int *wsr;             /* [ng + 1] */
    int *wss;             /* [nv + 1] */
    DAQPSettings *settings;
    DAQPProblem *qp;
    DAQPWorkspace *daqp;
    /* scalars of the step */
    int rE;               /* pinned rank */
    int njpin;            /* joints fixed by pinned joint rows: at n the rank is n */
    int iterations;       /* DAQP and fallback iterations, all QPs of the step */
    double mu;            /* damping of the level being solved */
    double margin;        /* widening of the hard bounds and of the met rows above */
} itasc_rt_t;

/* start of a cascade: nothing pinned but joints whose bounds coincide; u = 0 clipped */
ITASC_RT_FN void itasc_rt_begin(itasc_rt_t *c);
/* one level (stage < nl) or the final stage (stage == nl); the DAQP exit flag (> 0 ok) */
ITASC_RT_FN int itasc_rt_solve_level(itasc_rt_t *c, int stage);
/* pin what level `stage` reached for the levels below */
ITASC_RT_FN void itasc_rt_pin_level(itasc_rt_t *c, int stage);
ITASC_RT_FN double itasc_rt_clip(double v, double lo, double hi);

#endif /* ITASC_RT_KERNEL_DECLARED */
#endif

#if !defined(ITASC_PART) || ITASC_PART == 3

static double itasc_rt_bound(double b) {
    /* |b| >= BIG (or +-inf) means "no bound"; DAQP's own infinity is 1e30 */
    if (b >= ITASC_RT_BIG) return DAQP_INF;
    if (b <= -ITASC_RT_BIG) return -DAQP_INF;
    return b;
}

ITASC_RT_FN double itasc_rt_clip(double v, double lo, double hi) {
    if (isfinite(lo) && v < lo) v = lo;
    if (isfinite(hi) && v > hi) v = hi;
    return v;
}

/* a~' v for row r in u-space, a~ = a / sqrt(Wq): one product for a joint row */
static double itasc_rt_row_dot(const itasc_rt_t *c, int r, const double *v) {
    const int n = c->n, j = c->row_joint[r];
    const double *ar = c->at + (size_t)r * n;
    double t = 0.0;
    int k;
    if (j >= 0) return ar[j] * c->isw[j] * v[j];
    for (k = 0; k < n; ++k) t += ar[k] * c->isw[k] * v[k];
    return t;
}

/* a~ = a / sqrt(Wq) of row r into a (n) */
static void itasc_rt_row_scaled(const itasc_rt_t *c, int r, double *a) {
    const int n = c->n;
    const double *ar = c->at + (size_t)r * n;
    int k;
    for (k = 0; k < n; ++k) a[k] = ar[k] * c->isw[k];
}

/* Pin row a (in u-space) as an equality: if it is independent of the rows pinned so far,
 * a Householder reflection of the null-space columns turns the first of them into the
 * normalised projection of a, which then joins the pinned span.  A dependent row holds
 * through the others and is skipped. */
static void itasc_rt_pin_equality(itasc_rt_t *c, const double *a) {
    const int n = c->n, nn = n - c->rE;
    double *b = c->hb, *v = c->hv;
    double nb = 0.0, na = 0.0, vv, sg;
    int i, k, j, nz;
    if (nn <= 0) return;
    /* b = N' a, accumulated row by row of Q (contiguous) and skipping the zeros of a
     * (unit rows of the hard bounds, rows of joints a feature does not depend on) */
    for (k = 0; k < nn; ++k) b[k] = 0.0;
    for (i = 0; i < n; ++i) {
        const double ai = a[i];
        const double *qi = c->Q + i * n + c->rE;
        if (ai == 0.0) continue;
        na += ai * ai;
        for (k = 0; k < nn; ++k) b[k] += qi[k] * ai;
    }
    for (k = 0; k < nn; ++k) nb += b[k] * b[k];
    if (!(nb > ITASC_RT_DEP_TOL * ITASC_RT_DEP_TOL * na) || !(nb > 0.0)) return;
    nb = sqrt(nb);
    sg = b[0] >= 0.0 ? 1.0 : -1.0;
    for (k = 0; k < nn; ++k) v[k] = b[k];
    v[0] += sg * nb;
    vv = 0.0;
    nz = 0;
    for (k = 0; k < nn; ++k) {
        vv += v[k] * v[k];
        if (v[k] != 0.0) c->hidx[nz++] = k;
    }
    if (vv > 0.0 && 2 * nz < nn) {
        /* sparse v (a joint row, or a row on joints no reflection has mixed yet): the
         * same reflection, touching only v's nonzeros */
        for (i = 0; i < n; ++i) {
            double *row = c->Q + i * n + c->rE, t = 0.0;
            for (j = 0; j < nz; ++j) t += row[c->hidx[j]] * v[c->hidx[j]];
            if (t == 0.0) continue; /* a row the reflection does not reach */
            t *= 2.0 / vv;
            for (j = 0; j < nz; ++j) row[c->hidx[j]] -= t * v[c->hidx[j]];
        }
    } else if (vv > 0.0) {
        for (i = 0; i < n; ++i) {
            double *row = c->Q + i * n + c->rE, t = 0.0;
            for (k = 0; k < nn; ++k) t += row[k] * v[k];
            if (t == 0.0) continue; /* a row the reflection does not reach */
            t *= 2.0 / vv;
            for (k = 0; k < nn; ++k) row[k] -= t * v[k];
        }
    }
    ++c->rE;
}

/* Pin the joint row a_j e_j (in u-space). Once joint rows fix every joint the pinned
 * span is everything (rank n) whatever else was pinned, and no reflection is needed. While
 * no reflection has mixed joint j in, row j of the null-space basis N has one nonzero, at
 * column p: the reflection that pins e_j is then a swap of N's columns 0 and p (with a
 * sign), done as one. */
static void itasc_rt_pin_joint(itasc_rt_t *c, int j, double aj) {
    const int n = c->n, nn = n - c->rE;
    const double *qj = c->Q + j * n + c->rE;
    int i, k, p = -1, nz = 0;
    if (c->jpin[j]) return; /* e_j is pinned already: dependent */
    c->jpin[j] = 1;
    if (++c->njpin >= n) {
        c->rE = n;
        return;
    }
    if (nn <= 0) return;
    for (k = 0; k < nn; ++k)
        if (qj[k] != 0.0) {
            p = k;
            ++nz;
        }
    if (nz == 0 || (nz == 1 && !(fabs(qj[p]) > ITASC_RT_DEP_TOL))) return; /* dependent */
    if (nz == 1) {
        /* b = N' a_j e_j = beta e_p: the reflection maps column 0 to -sign(beta) column p
         * and column p to -sign(beta) column 0 (p = 0: column 0 to minus itself) */
        const double s = aj * qj[p] > 0.0 ? -1.0 : 1.0;
        for (i = 0; i < n; ++i) {
            double *row = c->Q + i * n + c->rE;
            const double t0 = row[0];
            if (p == 0) {
                row[0] = -t0;
            } else {
                row[0] = s * row[p];
                row[p] = s * t0;
            }
        }
        ++c->rE;
        return;
    }
    for (k = 0; k < n; ++k) c->ha[k] = 0.0;
    c->ha[j] = aj;
    itasc_rt_pin_equality(c, c->ha);
}

/* up = projection of u onto the pinned span (u satisfies every pinned equality): Q_E Q_E' u
 * or, where fewer directions are free than pinned, u - N N' u (both passes along rows of
 * Q, the same point to rounding) */
static void itasc_rt_project(itasc_rt_t *c, const double *u) {
    const int n = c->n, rE = c->rE, nn = n - rE;
    double *t = c->hb;
    int i, k;
    if (rE >= n) { /* everything pinned (joint rows fix every joint): up = u */
        for (i = 0; i < n; ++i) c->up[i] = u[i];
        return;
    }
    if (nn < rE) {
        for (k = 0; k < nn; ++k) t[k] = 0.0;
        for (i = 0; i < n; ++i) {
            const double *qi = c->Q + i * n + rE;
            const double ui = u[i];
            if (ui == 0.0) continue;
            for (k = 0; k < nn; ++k) t[k] += qi[k] * ui;
        }
        for (i = 0; i < n; ++i) {
            const double *qi = c->Q + i * n + rE;
            double v = 0.0;
            for (k = 0; k < nn; ++k) v += t[k] * qi[k];
            c->up[i] = u[i] - v;
        }
        return;
    }
    for (k = 0; k < rE; ++k) t[k] = 0.0;
    for (i = 0; i < n; ++i) {
        const double *qi = c->Q + i * n;
        const double ui = u[i];
        if (ui == 0.0) continue;
        for (k = 0; k < rE; ++k) t[k] += qi[k] * ui;
    }
    for (i = 0; i < n; ++i) {
        const double *qi = c->Q + i * n;
        double v = 0.0;
        for (k = 0; k < rE; ++k) v += t[k] * qi[k];
        c->up[i] = v;
    }
}

ITASC_RT_FN void itasc_rt_begin(itasc_rt_t *c) {
    const int n = c->n;
    int i;
    c->rE = 0;
    c->njpin = 0;
    c->iterations = 0;
    for (i = 0; i < n; ++i) c->jpin[i] = 0;
    for (i = 0; i < n * n; ++i) c->Q[i] = 0.0;
    for (i = 0; i < n; ++i) {
        c->Q[i * n + i] = 1.0;
        /* the first stage's start point (see fallback): 0 clipped to the bounds */
        c->u[i] = itasc_rt_clip(0.0, c->lo[i], c->hi[i]) * c->sw[i];
    }
    for (i = 0; i < n; ++i) {
        if (c->lo[i] == c->hi[i]) {
            c->u[i] = c->lo[i] * c->sw[i];
            itasc_rt_pin_joint(c, i, 1.0);
        }
    }
    itasc_rt_project(c, c->u);
}

/* Append a general constraint lo <= g' u + (slack) <= hi, u = up + N z, to the QP in the
 * scaled variables zeta = [z / sz, s_i / ss]; `a` is the row in u-space (unit >= 0: the
 * row is a[unit] e_unit, a hard bound).  A row without a component in the free
 * directions is dropped (it is fixed by the pinned rows). */
static int itasc_rt_add_row(itasc_rt_t *c, int ng, int nv, const double *a, int unit,
                            double lo, double hi, int slack_col, double ss, double sz,
                            int equality) {
    const int n = c->n, nn = n - c->rE;
    double *row = c->M + (size_t)ng * nv;
    double off = 0.0, nr = 0.0, na = 0.0, nz = 0.0;
    int i, k;
    if (unit >= 0) { /* the same sums with their only nonzero term */
        const double aj = a[unit];
        const double *qj = c->Q + unit * n + c->rE;
        off = aj * c->up[unit];
        na = aj * aj;
        for (k = 0; k < nn; ++k) row[k] = aj * qj[k];
    } else {
        /* row = N' a, accumulated along rows of Q (contiguous), skipping the zeros of a */
        for (k = 0; k < nn; ++k) row[k] = 0.0;
        for (i = 0; i < n; ++i) {
            const double ai = a[i];
            const double *qi = c->Q + i * n + c->rE;
            if (ai == 0.0) continue;
            off += ai * c->up[i];
            na += ai * ai;
            for (k = 0; k < nn; ++k) row[k] += ai * qi[k];
        }
    }
    for (k = 0; k < nn; ++k) nz += row[k] * row[k];
    /* A row (nearly) inside the pinned span is fixed by the pinned rows: its free part is
     * rounding noise, which normalising would blow up into a spurious constraint. */
    if (!(nz > ITASC_RT_DEP_TOL * ITASC_RT_DEP_TOL * na))
        for (k = 0; k < nn; ++k) row[k] = 0.0;
    for (k = 0; k < nn; ++k) {
        const double t = row[k] * sz;
        row[k] = t;
        nr += t * t;
    }
    for (k = nn; k < nv; ++k) row[k] = 0.0;
    if (slack_col >= 0) { /* the zeros before it add nothing to nr */
        row[nn + slack_col] = ss;
        nr += ss * ss;
    }
    if (!(nr > 0.0)) return ng;
    nr = 1.0 / sqrt(nr); /* unit-norm rows: DAQP's tolerances are then relative */
    for (k = 0; k < nn; ++k) row[k] *= nr;
    if (slack_col >= 0) row[nn + slack_col] *= nr;
    lo = lo <= -DAQP_INF ? -DAQP_INF : (lo - off) * nr;
    hi = hi >= DAQP_INF ? DAQP_INF : (hi - off) * nr;
    c->dlower[ng] = lo;
    c->dupper[ng] = hi;
    c->sense[ng] = equality ? (ACTIVE + IMMUTABLE) : 0;
    return ng + 1;
}

/* Orthogonal factorisation of the working-set rows M_W = L Qw (rows ws[0..na-1] of M;
 * Qw's rows orthonormal, Gram-Schmidt applied twice; L lower triangular, row-major with
 * stride nv), for rows from..na-1, those before being factored already.  Returns 0 if a
 * row is (nearly) dependent on those before it. */
static int itasc_rt_ws_factor(itasc_rt_t *c, int nv, const int *ws, int from, int na) {
    double *qw = c->qw, *lw = c->lw;
    int i, j, k, pass;
    for (i = from; i < na; ++i) {
        const double *m = c->M + (size_t)ws[i] * nv;
        double *qi = qw + (size_t)i * nv, nr = 0.0;
        for (j = 0; j < nv; ++j) qi[j] = m[j];
        for (k = 0; k <= i; ++k) lw[(size_t)i * nv + k] = 0.0;
        for (pass = 0; pass < 2; ++pass)
            for (k = 0; k < i; ++k) {
                const double *qk = qw + (size_t)k * nv;
                double t = 0.0;
                for (j = 0; j < nv; ++j) t += qk[j] * qi[j];
                for (j = 0; j < nv; ++j) qi[j] -= t * qk[j];
                lw[(size_t)i * nv + k] += t;
            }
        for (j = 0; j < nv; ++j) nr += qi[j] * qi[j];
        nr = sqrt(nr);
        if (!(nr > ITASC_RT_DEP_TOL)) return 0;
        lw[(size_t)i * nv + i] = nr;
        for (j = 0; j < nv; ++j) qi[j] /= nr;
    }
    return 1;
}

/* Does zeta meet every row of the stage's LDP to PRIMAL_TOL (rows are unit norm)? */
static int itasc_rt_ldp_feasible(const itasc_rt_t *c, int nv, int ng, const double *z) {
    int i, j;
    for (i = 0; i < ng; ++i) {
        const double *m = c->M + (size_t)i * nv;
        double v = 0.0;
        for (j = 0; j < nv; ++j) v += m[j] * z[j];
        if (!isfinite(v) || v < c->dlower[i] - ITASC_RT_PRIMAL_TOL ||
            v > c->dupper[i] + ITASC_RT_PRIMAL_TOL)
            return 0;
    }
    return 1;
}

/* Polish DAQP's solution on its final working set W: the LDP's minimiser on W is
 * zeta = M_W' l with (M_W M_W') l = b_W, and DAQP holds that system's factors L D L'.  It
 * reaches W through rank-one updates and downdates of those factors, whose rounding adds
 * up, and the system's condition is W's squared: where slack columns make W ill conditioned
 * (smallest singular value ~1e-5 where a level is infeasible) DAQP's zeta is off by up to
 * 1e-5 although W is right (and u = sz zeta amplifies that).  Iterative refinement with
 * DAQP's own factors, zeta += M_W' (L D L')^-1 (b_W - M_W zeta), restores it to rounding
 * in one to three passes of O(nv |W|) each.  The polished point is kept only if it meets
 * every row. */
static void itasc_rt_refine(itasc_rt_t *c, int nv, int ng) {
    const DAQPWorkspace *d = c->daqp;
    const int na = d->n_active;
    double *r = c->bw, *z = c->zr, *dz = c->dz, moved = 0.0, last_step = INFINITY;
    int i, j, k, pass;
    if (na <= 0 || na > nv) return;
    for (i = 0; i < na; ++i) {
        const int ri = d->WS[i];
        if (ri < 0 || ri >= ng || !(c->D[i] > 0.0)) return;
        c->wsr[i] = ri;
    }
    for (j = 0; j < nv; ++j) z[j] = c->zeta[j];
    for (pass = 0; pass < 3; ++pass) {
        double step = 0.0, zmax = 0.0;
        for (i = 0; i < na; ++i) {
            const int ri = c->wsr[i];
            const double *m = c->M + (size_t)ri * nv;
            double v = (c->sense[ri] & LOWER) ? c->dlower[ri] : c->dupper[ri];
            if (!(fabs(v) < DAQP_INF)) return;
            for (j = 0; j < nv; ++j) v -= m[j] * z[j];
            r[i] = v;
        }
        /* (L D L') l = r: L unit lower triangular, row i packed from i (i + 1) / 2 */
        for (i = 0; i < na; ++i)
            for (k = 0; k < i; ++k) r[i] -= c->L[i * (i + 1) / 2 + k] * r[k];
        for (i = 0; i < na; ++i) r[i] /= c->D[i];
        for (k = na - 1; k > 0; --k) { /* L' l = ., by columns of L' (rows of L) */
            const double *lk = c->L + k * (k + 1) / 2, rk = r[k];
            for (i = 0; i < k; ++i) r[i] -= lk[i] * rk;
        }
        for (j = 0; j < nv; ++j) dz[j] = 0.0;
        for (i = 0; i < na; ++i) { /* dz = M_W' l, along the rows of M */
            const double *m = c->M + (size_t)c->wsr[i] * nv, li = r[i];
            for (j = 0; j < nv; ++j) dz[j] += li * m[j];
        }
        for (j = 0; j < nv; ++j) {
            z[j] += dz[j];
            step += dz[j] * dz[j];
            zmax = fabs(z[j]) > zmax ? fabs(z[j]) : zmax;
        }
        moved += sqrt(step);
        /* refinement contracts when it works: a growing correction means it does not */
        if (!isfinite(step) || !(step < last_step)) return;
        last_step = step;
        /* one pass shrinks the error by ~cond(M_W M_W') * 1e-16: after a step this small
         * what is left is below rounding */
        if (sqrt(step) <= 1e-10 * (1.0 + zmax)) break;
    }
    /* DAQP's point meets every row to PRIMAL_TOL; moving it by less keeps it within
     * twice that, otherwise check */
    if (moved <= ITASC_RT_PRIMAL_TOL || itasc_rt_ldp_feasible(c, nv, ng, z))
        for (j = 0; j < nv; ++j) c->zeta[j] = z[j];
}

/* Primal active-set method for the stage's LDP, min |zeta|^2 over lo <= M zeta <= hi,
 * started at c->zeta, which meets every row (each stage inherits a feasible point from the
 * one before).  It is the fallback where DAQP, a dual method, calls such a stage
 * infeasible: that verdict is then always wrong, and comes from near-degenerate working
 * sets at a saturated level.  The working set's factorisation is extended by one row per
 * added constraint (O(nv na)) and refactored from the dropped row on (O(nv na^2) at
 * most).  Iterations: at most 3 nv + 20 (and the iteration cap); every spec's stages need
 * fewer than 30 (tests: 25 at most per step, all stages together).  Returns EXIT_OPTIMAL,
 * EXIT_ITERLIMIT, or EXIT_INFEASIBLE where rounding makes a row that must join the
 * working set dependent on it; c->zeta holds the last iterate, feasible throughout. */
static int itasc_rt_primal_ldp(itasc_rt_t *c, int nv, int ng, int *iters) {
    double *z = c->zeta, *pdir = c->zr, *cc = c->bw;
    int *ws = c->wsr, *side = c->wss;
    int na = 0, it, i, j, k, cap;
    int pass;
    /* start: the equality rows, then the rows z meets with equality, while independent */
    for (pass = 0; pass < 2; ++pass)
        for (i = 0; i < ng; ++i) {
            const double *m = c->M + (size_t)i * nv;
            const int eq = (c->sense[i] & IMMUTABLE) != 0;
            double v = 0.0;
            int sd = 0;
            if (eq != (pass == 0) || na >= nv) continue;
            for (j = 0; j < nv; ++j) v += m[j] * z[j];
            if (eq) sd = -1;
            else if (c->dlower[i] > -DAQP_INF && v <= c->dlower[i] + ITASC_RT_ZERO_TOL) sd = -1;
            else if (c->dupper[i] < DAQP_INF && v >= c->dupper[i] - ITASC_RT_ZERO_TOL) sd = 1;
            if (!sd) continue;
            ws[na] = i;
            side[na] = eq ? 0 : sd;
            if (itasc_rt_ws_factor(c, nv, ws, na, na + 1)) ++na;
        }
    cap = 3 * nv + 20 < c->iter_cap ? 3 * nv + 20 : c->iter_cap;
    for (it = 0; it < cap; ++it) {
        double alpha = 1.0, pn = 0.0, zn = 0.0, widen;
        int block = -1, bside = 0;
        ++*iters;
        /* step to the minimum on the working set: pdir = -(z projected onto null(M_W)) */
        for (i = 0; i < na; ++i) {
            const double *qi = c->qw + (size_t)i * nv;
            double t = 0.0;
            for (j = 0; j < nv; ++j) t += qi[j] * z[j];
            cc[i] = t;
        }
        for (j = 0; j < nv; ++j) {
            double t = z[j];
            for (i = 0; i < na; ++i) t -= cc[i] * c->qw[(size_t)i * nv + j];
            pdir[j] = -t;
            pn += t * t;
            zn += z[j] * z[j];
        }
        if (pn <= 1e-24 * (1.0 + zn)) {
            /* at the minimum on W: z = M_W' mu, L' mu = c; drop the row whose multiplier
             * has the wrong sign the most (mu >= 0 at a lower bound, <= 0 at an upper) */
            double worst = 0.0;
            int drop = -1;
            for (i = na - 1; i >= 0; --i) {
                for (k = i + 1; k < na; ++k) cc[i] -= c->lw[(size_t)k * nv + i] * cc[k];
                cc[i] /= c->lw[(size_t)i * nv + i];
            }
            for (i = 0; i < na; ++i) {
                const double bad = side[i] < 0 ? -cc[i] : side[i] > 0 ? cc[i] : 0.0;
                if (bad > worst + 1e-12 * (1.0 + fabs(cc[i]))) {
                    worst = bad;
                    drop = i;
                }
            }
            if (drop < 0) return EXIT_OPTIMAL;
            for (i = drop; i + 1 < na; ++i) {
                ws[i] = ws[i + 1];
                side[i] = side[i + 1];
            }
            --na;
            if (!itasc_rt_ws_factor(c, nv, ws, drop, na)) return EXIT_INFEASIBLE;
            continue;
        }
        /* longest feasible step along pdir, up to 1, against bounds widened by a
         * tolerance that grows each iteration (EXPAND, Gill, Murray, Saunders and Wright
         * 1989): at a degenerate vertex (more rows tight than variables) steps are then
         * longer than zero and the method does not cycle (without it, 6 of 20,000 random
         * degenerate LDPs spent the cap on zero-length steps; with it, none).  At most
         * (cap + 1) 1e-15 in zeta, times sz (1e3 at the default EPS) in the scaled joint
         * velocities: 4e-10 at 100 QP variables, inside FIX_TOL, which the stages below
         * rely on. */
        widen = (it + 1) * 1e-15;
        for (i = 0; i < ng; ++i) {
            const double *m = c->M + (size_t)i * nv;
            double v = 0.0, dv = 0.0, t;
            for (k = 0; k < na; ++k)
                if (ws[k] == i) break;
            if (k < na) continue;
            for (j = 0; j < nv; ++j) {
                v += m[j] * z[j];
                dv += m[j] * pdir[j];
            }
            if (dv > 1e-14 && c->dupper[i] < DAQP_INF) {
                t = (c->dupper[i] + widen - v) / dv;
                if (t < alpha) { alpha = t > 0.0 ? t : 0.0; block = i; bside = 1; }
            } else if (dv < -1e-14 && c->dlower[i] > -DAQP_INF) {
                t = (c->dlower[i] - widen - v) / dv;
                if (t < alpha) { alpha = t > 0.0 ? t : 0.0; block = i; bside = -1; }
            }
        }
        for (j = 0; j < nv; ++j) z[j] += alpha * pdir[j];
        if (block >= 0 && na < nv) {
            ws[na] = block;
            side[na] = bside;
            /* a blocking row has a component along pdir, in the null space of W: it is
             * independent of W unless rounding says otherwise */
            if (!itasc_rt_ws_factor(c, nv, ws, na, na + 1)) return EXIT_INFEASIBLE;
            ++na;
        }
    }
    return EXIT_ITERLIMIT;
}

/* Where DAQP declines a stage: the stage's start point, which meets its rows by
 * construction -- the last solution u (the rows pinned from it hold exactly, the hard
 * bounds and met bands above with FIX_TOL to spare) in the free directions, and for this
 * level's rows the slacks that make them hold -- then the primal method from there.  The
 * start may miss a row by rounding only; its bound is widened by that much (up to
 * RETRY_TOL), anything more means the stage really is infeasible. */
static int itasc_rt_fallback(itasc_rt_t *c, int stage, int nn, int nv, int ng, double sz,
                             int *iters) {
    const int n = c->n, mk = nv - nn;
    const int *rows = c->rows + (size_t)stage * c->maxk;
    int i, j, r;
    for (i = 0; i < nn; ++i) {
        double t = 0.0;
        for (j = 0; j < n; ++j) t += c->Q[j * n + c->rE + i] * (c->u[j] - c->up[j]);
        c->zeta[i] = t / sz;
    }
    for (i = 0; i < mk; ++i) {
        double v = 0.0, cl;
        r = rows[i];
        for (j = 0; j < n; ++j) v += c->at[(size_t)r * n + j] * c->isw[j] * c->u[j];
        cl = v < c->lb[r] ? c->lb[r] : v > c->ub[r] ? c->ub[r] : v;
        c->zeta[nn + i] = (cl - v) * sqrt(c->wr[r]);
    }
    for (i = 0; i < ng; ++i) {
        const double *m = c->M + (size_t)i * nv;
        double v = 0.0;
        for (j = 0; j < nv; ++j) v += m[j] * c->zeta[j];
        if (!isfinite(v) || v < c->dlower[i] - ITASC_RT_RETRY_TOL ||
            v > c->dupper[i] + ITASC_RT_RETRY_TOL)
            return EXIT_INFEASIBLE;
        if (c->sense[i] & IMMUTABLE) {
            c->dlower[i] = c->dupper[i] = v; /* slack rows: exact by construction */
            continue;
        }
        if (v < c->dlower[i]) c->dlower[i] = v;
        if (v > c->dupper[i]) c->dupper[i] = v;
    }
    return itasc_rt_primal_ldp(c, nv, ng, iters);
}

/* ---- the QP cascade: level slacks, the fast path, DAQP stages, pinning a level ---- */

/* Bounds [l, h] of a band row r of a level above that was met, as a stage inherits it:
 * its own bounds widened to hold its value v at the last solution, with a margin (a row
 * met only to FIX_TOL would otherwise sit exactly on its bound, where DAQP may call the QP
 * infeasible). */
static void itasc_rt_met_row_bounds(const itasc_rt_t *c, int r, double v, double *l,
                                    double *h) {
    *l = itasc_rt_bound(c->lb[r]) - c->margin;
    *h = itasc_rt_bound(c->ub[r]) + c->margin;
    if (*l > -DAQP_INF && v - c->margin < *l) *l = v - c->margin;
    if (*h < DAQP_INF && v + c->margin > *h) *h = v + c->margin;
}

/* Slacks of the level's rows from the qdot found (c->x), s = clip(v, lb, ub) - v with
 * v = A qdot: consistent with qdot to rounding, where DAQP's own s is only as accurate as
 * the solve. The side each band row ended on is the fast path's guess at the next step. */
static void itasc_rt_level_slacks(itasc_rt_t *c, int stage) {
    const int n = c->n;
    const int mk = stage < c->nl ? c->nrows[stage] : 0;
    const int *rows = c->rows + (size_t)stage * c->maxk;
    int i, j, r;
    for (i = 0; i < mk; ++i) {
        double v = 0.0, cl;
        r = rows[i];
        j = c->row_joint[r];
        if (j >= 0) {
            v = c->at[(size_t)r * n + j] * c->x[j];
        } else {
            for (j = 0; j < n; ++j) v += c->at[(size_t)r * n + j] * c->x[j];
        }
        cl = v;
        if (cl < c->lb[r]) cl = c->lb[r];
        if (cl > c->ub[r]) cl = c->ub[r];
        c->slack[r] = cl - v;
        c->vrow[r] = v;
        c->bstate[r] = cl > v ? -1 : cl < v ? 1 : 0;
    }
}

/* Cholesky G = L L' in place (lower triangle, row-major, stride ld), G (k x k) with mu
 * added to its diagonal; then L L' z = g. The diagonal keeps 1 / L_ii: a multiplication
 * where a division would cost ten times its latency. Returns 0 if G is not positive
 * definite. */
static int itasc_rt_chol_solve(double *G, int k, int ld, double mu, const double *g,
                               double *z) {
    int i, e, l;
    for (i = 0; i < k; ++i) {
        double dgl = G[i * ld + i] + mu, inv;
        for (l = 0; l < i; ++l) dgl -= G[i * ld + l] * G[i * ld + l];
        if (!(dgl > 0.0) || !isfinite(dgl)) return 0;
        inv = 1.0 / sqrt(dgl);
        G[i * ld + i] = inv;
        for (e = i + 1; e < k; ++e) {
            double t = G[e * ld + i];
            for (l = 0; l < i; ++l) t -= G[e * ld + l] * G[i * ld + l];
            G[e * ld + i] = t * inv;
        }
    }
    for (i = 0; i < k; ++i) {
        double t = g[i];
        for (l = 0; l < i; ++l) t -= G[i * ld + l] * z[l];
        z[i] = t * G[i * ld + i];
    }
    for (i = k - 1; i >= 0; --i) {
        double t = z[i];
        for (l = i + 1; l < k; ++l) t -= G[l * ld + i] * z[l];
        z[i] = t * G[i * ld + i];
    }
    return 1;
}

/* x = (L L')^-1 b with the factor chol_solve left in G (1 / L_ii on the diagonal) */
static void itasc_rt_chol_apply(const double *G, int k, int ld, const double *b, double *x) {
    int i, l;
    for (i = 0; i < k; ++i) {
        double t = b[i];
        for (l = 0; l < i; ++l) t -= G[i * ld + l] * x[l];
        x[i] = t * G[i * ld + i];
    }
    for (i = k - 1; i >= 0; --i) {
        double t = x[i];
        for (l = i + 1; l < k; ++l) t -= G[l * ld + i] * x[l];
        x[i] = t * G[i * ld + i];
    }
}

/* How fast_solve factored G = sum w m m' + mu I, for G^-1 v afterwards (ginv) */
typedef struct {
    int mode;   /* 0 nothing (G = mu I), 1 d I, 2 dual (K = M M' + mu W^-1), 3 normal */
    int na, nc; /* active rows; coupled variables (normal equations) */
    double d;   /* the diagonal of G in modes 0 and 1 */
    double mu;
} itasc_rt_gfac;

/* out = G^-1 v (nn), with fast_solve's factorisation (f): in the dual form
 * G^-1 = (I - M' K^-1 M) / mu (Woodbury), in the normal form the decoupled variables by
 * their diagonal and the coupled ones by the Cholesky factor. */
static void itasc_rt_ginv(itasc_rt_t *c, const itasc_rt_gfac *f, const double *mrow,
                          const int *act, int nn, const double *v, double *out) {
    double *y = c->zldl, *r = c->xold;
    int i, k;
    if (f->mode <= 1) {
        for (k = 0; k < nn; ++k) out[k] = v[k] / f->d;
        return;
    }
    if (f->mode == 2) {
        for (i = 0; i < f->na; ++i) {
            const double *m = mrow + (size_t)act[i] * nn;
            double t = 0.0;
            for (k = 0; k < nn; ++k) t += m[k] * v[k];
            r[i] = t;
        }
        itasc_rt_chol_apply(c->qw, f->na, f->na, r, y);
        for (k = 0; k < nn; ++k) out[k] = v[k];
        for (i = 0; i < f->na; ++i) {
            const double *m = mrow + (size_t)act[i] * nn;
            for (k = 0; k < nn; ++k) out[k] -= y[i] * m[k];
        }
        for (k = 0; k < nn; ++k) out[k] /= f->mu;
        return;
    }
    for (k = 0; k < nn; ++k) {
        const int ck = c->hidx[k];
        if (ck >= 0) r[ck] = v[k];
        else out[k] = v[k] / (c->dupper[k] + f->mu);
    }
    itasc_rt_chol_apply(c->qw, f->nc, f->nc, r, y);
    for (k = 0; k < nn; ++k)
        if (c->hidx[k] >= 0) out[k] = y[c->hidx[k]];
}

/* The minimiser z (nn) of sum_i w_i (m_i'z - t_i)^2 + mu |z|^2 over the `na` rows
 * act[0..na-1] of the stage (m_i = mrow + act[i] nn, targets t, weights wa, dj = w a~_j^2
 * of a joint row on joint jrow[i]). Normal
 * equations (sum w m m' + mu I) z = sum w t m where the rows are many; their dual form
 * z = M'y, (M M' + mu W^-1) y = t (the same z: (mu I + M'WM) M' = M'W (M M' + mu W^-1))
 * where they are few, so that a level of 6 rows in 60 joints costs a 6 x 6 system; and
 * z = sum w t m / (d + mu) where they are joint rows, one on every joint, with one d
 * (a posture on all joints: sum w m m' = N' diag(d) N = d I, N's columns orthonormal).
 * 0 if the system is not positive definite. */
static int itasc_rt_fast_solve(itasc_rt_t *c, const double *mrow, int nn, const int *act,
                               const int *jrow, const double *t, const double *wa,
                               const double *dj, const int *nzm, int na, double mu,
                               double *z, itasc_rt_gfac *f) {
    double *G = c->qw, *g = c->bw, *y = c->dz, *dd = c->dupper, *lv = c->dlower;
    int *cmap = c->hidx, *li = c->iscr;
    int i, k, e, nc;
    f->mode = 0;
    f->na = na;
    f->nc = 0;
    f->d = mu;
    f->mu = mu;
    for (k = 0; k < nn; ++k) z[k] = 0.0;
    if (na == 0 || nn == 0) return 1;
    if (na == c->n) { /* joint rows on every joint with one d: sum w m m' = d N'N = d I */
        int uniform = 1;
        for (k = 0; k < c->n; ++k) c->hidx[k] = 0;
        for (i = 0; i < na && uniform; ++i) {
            const int j = jrow[i];
            if (j < 0 || c->hidx[j] || dj[i] != dj[0]) uniform = 0;
            else c->hidx[j] = 1;
        }
        if (uniform) {
            for (i = 0; i < na; ++i) {
                const double *m = mrow + (size_t)act[i] * nn;
                const double s = wa[i] * t[i];
                for (k = 0; k < nn; ++k) z[k] += s * m[k];
            }
            for (k = 0; k < nn; ++k) z[k] /= dj[0] + mu;
            f->mode = 1;
            f->d = dj[0] + mu;
            return 1;
        }
    }
    if (2 * na <= nn) {
        for (i = 0; i < na; ++i) {
            const double *mi = mrow + (size_t)act[i] * nn;
            for (e = 0; e <= i; ++e) {
                const double *me = mrow + (size_t)act[e] * nn;
                double dot = 0.0;
                for (k = 0; k < nn; ++k) dot += mi[k] * me[k];
                G[i * na + e] = dot;
            }
            G[i * na + i] += mu / wa[i] - mu; /* chol_solve adds mu to every diagonal */
        }
        if (!itasc_rt_chol_solve(G, na, na, mu, t, y)) return 0;
        for (i = 0; i < na; ++i) {
            const double *m = mrow + (size_t)act[i] * nn;
            for (k = 0; k < nn; ++k) z[k] += y[i] * m[k];
        }
        f->mode = 2;
        return 1;
    }
    /* Normal equations. A variable only rows with a single nonzero in m touch (a joint
     * row while its joint's column of Q is still a unit vector) is decoupled from the
     * others: its equation is G_kk z_k = g_k. The coupled ones, those a row with several
     * nonzeros reaches, form a smaller dense system (the arm's joints, beside a hand's
     * synergy rows). */
    for (k = 0; k < nn; ++k) {
        cmap[k] = 0;
        g[k] = 0.0;
        dd[k] = 0.0;
    }
    for (i = 0; i < na; ++i) {
        const double *m = mrow + (size_t)act[i] * nn;
        if (nzm[act[i]] > 1)
            for (k = 0; k < nn; ++k)
                if (m[k] != 0.0) cmap[k] = 1;
    }
    for (k = 0, nc = 0; k < nn; ++k) cmap[k] = cmap[k] ? nc++ : -1;
    for (k = 0; k < nc * nc; ++k) G[k] = 0.0;
    for (i = 0; i < na; ++i) {
        const double *m = mrow + (size_t)act[i] * nn;
        int nl = 0;
        for (k = 0; k < nn; ++k) {
            const double wm = wa[i] * m[k];
            if (wm == 0.0) continue; /* zeros of m: a joint row, joints a row misses */
            g[k] += wm * t[i];
            if (cmap[k] < 0) {
                dd[k] += wm * m[k];
                continue;
            }
            lv[nl] = m[k]; /* the row's coupled nonzeros, in order */
            li[nl++] = cmap[k];
        }
        for (k = 0; k < nl; ++k) {
            const double wm = wa[i] * lv[k];
            double *gk = G + li[k] * nc;
            for (e = 0; e <= k; ++e) gk[li[e]] += wm * lv[e];
        }
    }
    for (k = 0; k < nn; ++k) {
        if (cmap[k] >= 0) {
            y[cmap[k]] = g[k];
        } else {
            if (!(dd[k] + mu > 0.0)) return 0;
            z[k] = g[k] / (dd[k] + mu);
        }
    }
    if (!itasc_rt_chol_solve(G, nc, nc, mu, y, g)) return 0;
    for (k = 0; k < nn; ++k)
        if (cmap[k] >= 0) z[k] = g[cmap[k]];
    f->mode = 3;
    f->nc = nc;
    return 1;
}

/* m = N' a~ (nn) of row r, a~ = a / sqrt(Wq), and a~' up; O(nn) for a joint row */
static double itasc_rt_row_m(itasc_rt_t *c, int r, int nn, double *m) {
    const int n = c->n, j0 = c->row_joint[r];
    double cup = 0.0;
    int j, k;
    for (k = 0; k < nn; ++k) m[k] = 0.0;
    if (j0 >= 0) {
        const double aj = c->at[(size_t)r * n + j0] * c->isw[j0];
        const double *qj = c->Q + j0 * n + c->rE;
        for (k = 0; k < nn; ++k) m[k] = qj[k] * aj;
        return aj * c->up[j0];
    }
    for (j = 0; j < n; ++j) {
        const double aj = c->at[(size_t)r * n + j] * c->isw[j];
        const double *qj = c->Q + j * n + c->rE;
        if (aj == 0.0) continue;
        cup += aj * c->up[j];
        for (k = 0; k < nn; ++k) m[k] += qj[k] * aj;
    }
    return cup;
}

/* ut = up + N z (n) */
static int itasc_rt_lift(const itasc_rt_t *c, int nn, const double *z, double *ut) {
    const int n = c->n;
    int j, k;
    for (j = 0; j < n; ++j) {
        const double *qj = c->Q + j * n + c->rE;
        double s = c->up[j];
        if (c->rE == 0) {
            s += z[j];
        } else {
            for (k = 0; k < nn; ++k) s += qj[k] * z[k];
        }
        if (!isfinite(s)) return 0;
        ut[j] = s;
    }
    return 1;
}

/* The stage's inequalities on the fast path's quadratic (the hard bounds and the met band
 * rows above, widened as the QP has them): from its minimiser z0, a primal active-set
 * method over them, each step the minimiser with the active ones as equalities,
 * z = z0 - G^-1 C' l, (C G^-1 C') l = C z0 - d, and KKT's sign checked on every multiplier
 * (an active bound must push the way it bounds, else it leaves the set). Usually the set
 * is empty or holds a bound or two. ut holds up + N z0 on entry. Returns 1 with z and
 * ut = up + N z meeting every inequality, 0 where it gives up (DAQP then solves the
 * stage). */
static int itasc_rt_fast_ineq(itasc_rt_t *c, int stage, int nn, int mk,
                              const itasc_rt_gfac *f, const double *mrow, const int *act,
                              double *z, double *ut) {
    const int n = c->n, nv = n + c->maxk;
    int kmax = n < (nv * nv) / (2 * (nn > 0 ? nn : 1)) ? n : (nv * nv) / (2 * (nn > 0 ? nn : 1));
    double *C = c->lw, *V, *S = c->L, *d = c->zeta, *lam = c->lam, *z0 = c->bw, *cv = c->hb;
    int *ids = c->wsr + mk, *side = c->sense + mk;
    int na = 0, nign = 0, it, i, j, k, l, r;
    if (kmax > (7 * nv) / 10) kmax = (7 * nv) / 10;
    V = C + (size_t)kmax * nn;
    for (k = 0; k < nn; ++k) z0[k] = z[k];
    for (it = 0; it < 3 * kmax + 6; ++it) {
        double worst = 0.0, dw = 0.0;
        int wid = -1, wside = 0;
        if (it > 0 && !itasc_rt_lift(c, nn, z, ut)) return 0; /* it 0: the caller's ut */
        for (j = 0; j < n; ++j) { /* hard bounds */
            const double x = ut[j] * c->isw[j];
            const double lo = itasc_rt_bound(c->lo[j]) - c->margin;
            const double hi = itasc_rt_bound(c->hi[j]) + c->margin;
            for (i = 0; i < na && ids[i] != j; ++i) {}
            if (i < na) continue;
            for (i = kmax - nign; i < kmax && ids[i] != j; ++i) {}
            if (i < kmax) continue;
            if (x - hi > worst) { worst = x - hi; wid = j; wside = 1; dw = hi; }
            if (lo - x > worst) { worst = lo - x; wid = j; wside = -1; dw = lo; }
        }
        for (k = 0; k < stage && k < c->nl; ++k) { /* met band rows above */
            const int *rk = c->rows + (size_t)k * c->maxk;
            for (l = 0; l < c->nrows[k]; ++l) {
                double lw, hw, vn;
                r = rk[l];
                if (!c->pin_ineq[r]) continue;
                for (i = 0; i < na && ids[i] != n + r; ++i) {}
                if (i < na) continue;
                for (i = kmax - nign; i < kmax && ids[i] != n + r; ++i) {}
                if (i < kmax) continue;
                itasc_rt_met_row_bounds(c, r, itasc_rt_row_dot(c, r, c->u), &lw, &hw);
                vn = itasc_rt_row_dot(c, r, ut);
                if (vn - hw > worst) { worst = vn - hw; wid = n + r; wside = 1; dw = hw; }
                if (lw - vn > worst) { worst = lw - vn; wid = n + r; wside = -1; dw = lw; }
            }
        }
        if (wid < 0) break; /* every inequality holds */
        if (na + nign >= kmax || na >= nn) return 0;
        /* the new active row in z: c'z <= d (side 1) or >= d (side -1) */
        {
            double *cr = C + (size_t)na * nn, cn = 0.0, an;
            if (wid < n) {
                const double *qj = c->Q + wid * n + c->rE;
                for (k = 0; k < nn; ++k) cr[k] = qj[k] * c->isw[wid];
                d[na] = dw - c->isw[wid] * c->up[wid];
                an = c->isw[wid] * c->isw[wid];
            } else {
                const double *ar = c->at + (size_t)(wid - n) * n;
                d[na] = dw - itasc_rt_row_m(c, wid - n, nn, cr);
                for (an = 0.0, j = 0; j < n; ++j) an += ar[j] * c->isw[j] * ar[j] * c->isw[j];
            }
            for (k = 0; k < nn; ++k) cn += cr[k] * cr[k];
            /* A row (nearly) inside the pinned span is fixed by the pinned rows, as
             * add_row drops it for DAQP: what it misses is rounding, not a constraint. */
            if (!(cn > ITASC_RT_DEP_TOL * ITASC_RT_DEP_TOL * an)) {
                ids[kmax - 1 - nign++] = wid;
                continue;
            }
        }
        ids[na] = wid;
        side[na] = wside;
        itasc_rt_ginv(c, f, mrow, act, nn, C + (size_t)na * nn, V + (size_t)na * nn);
        ++na;
        for (;;) { /* the minimiser on the active set; drop a row whose multiplier is wrong */
            double most = 0.0;
            int drop = -1;
            for (i = 0; i < na; ++i) {
                const double *ci = C + (size_t)i * nn;
                double t = -d[i];
                for (k = 0; k < nn; ++k) t += ci[k] * z0[k];
                cv[i] = t;
                for (l = 0; l <= i; ++l) {
                    const double *vl = V + (size_t)l * nn;
                    double sil = 0.0;
                    for (k = 0; k < nn; ++k) sil += ci[k] * vl[k];
                    S[i * na + l] = sil;
                }
            }
            if (!itasc_rt_chol_solve(S, na, na, 0.0, cv, lam)) return 0;
            for (i = 0; i < na; ++i) {
                const double m = lam[i] * side[i];
                if (m < most) { most = m; drop = i; }
            }
            if (drop < 0 || !(most < -1e-13 * (1.0 + fabs(lam[drop])))) break;
            for (i = drop; i + 1 < na; ++i) {
                for (k = 0; k < nn; ++k) {
                    C[(size_t)i * nn + k] = C[(size_t)(i + 1) * nn + k];
                    V[(size_t)i * nn + k] = V[(size_t)(i + 1) * nn + k];
                }
                d[i] = d[i + 1];
                ids[i] = ids[i + 1];
                side[i] = side[i + 1];
            }
            if (--na == 0) break;
        }
        for (k = 0; k < nn; ++k) z[k] = z0[k];
        for (i = 0; i < na; ++i) {
            const double *vi = V + (size_t)i * nn;
            for (k = 0; k < nn; ++k) z[k] -= lam[i] * vi[k];
        }
    }
    if (it >= 3 * kmax + 6) return 0;
    return 1;
}

/* Fast path: the stage solved without DAQP where no hard inequality binds (docs/abi.md,
 * "Fast path"). Its own rows are soft: an equality row costs w (v - b)^2, a band row
 * w dist(v, [lb, ub])^2 (v = a~'u, a~ = a / sqrt(Wq)), so the stage without its
 * inequalities (the hard bounds, the met band rows above) minimises a convex piecewise
 * quadratic in z (u = up + N z). Guess the side of its band each band row ends on (the
 * one it ended on at the last step, then the side the last minimiser left it on), and
 * minimise that guess's quadratic, sum w (m'z - t)^2 + mu |z|^2 (m = N' a~, t the guessed
 * target minus a~'up): where every band row lands on its guessed side (to rounding) that
 * point minimises the piecewise quadratic as well (the two agree there and the guess's is
 * never below it), and where it also meets the inequalities (widened as the QP has them)
 * it is the QP's solution: the QP is strictly convex. Returns 1 with c->u and c->x set,
 * 0 to solve the stage by DAQP. */
#if defined(ITASC_FALLBACK_ONLY) || defined(ITASC_NO_FAST_PATH)
#define ITASC_RT_FAST_PATH 0 /* test switches: every stage through DAQP (or the fallback) */
#else
#define ITASC_RT_FAST_PATH 1
#endif
static int itasc_rt_fast_path(itasc_rt_t *c, int stage, int nn, int mk) {
    const int n = c->n;
    const int *rows = c->rows + (size_t)stage * c->maxk;
    const double mu = stage < c->nl ? c->mu : 1.0;
    double *mrow = c->M;        /* [mk][nn] m of every own row */
    double *cup = c->lam;       /* [mk] a~'up */
    double *t = c->lam_star;    /* [na] targets of the active rows, minus a~'up */
    double *wa = c->xldl;       /* [na] their weights */
    double *dj = c->D;          /* [na] w a~_j^2 of a joint row, 0 for the others */
    double *z = c->zr, *ut = c->hv, *a = c->ha;
    int *act = c->wsr, *side = c->wss, *jrow = c->WS;
    int *nzm = c->sense;        /* [mk] nonzeros of each m */
    itasc_rt_gfac f;
    int i, j, k, r, round;
    for (i = 0; i < mk; ++i) {
        double *m = mrow + (size_t)i * nn;
        r = rows[i];
        if (c->lb[r] == c->ub[r]) {
            if (!(fabs(c->lb[r]) < ITASC_RT_BIG)) return 0;
            side[i] = 2; /* an equality: always active */
        } else {
            side[i] = c->bstate[r];
            if ((side[i] < 0 && !(c->lb[r] > -ITASC_RT_BIG)) ||
                (side[i] > 0 && !(c->ub[r] < ITASC_RT_BIG)))
                side[i] = 0;
        }
        /* m = N' a~ along the rows of Q, skipping the zeros of a~ (a joint row has one);
         * with nothing pinned yet N = I and m = a~ */
        for (k = 0; k < nn; ++k) m[k] = 0.0;
        j = c->row_joint[r];
        if (j >= 0) {
            const double aj = c->at[(size_t)r * n + j] * c->isw[j];
            const double *qj = c->Q + j * n + c->rE;
            cup[i] = aj * c->up[j];
            if (c->rE == 0) {
                m[j] = aj;
                nzm[i] = aj != 0.0;
                continue;
            }
            for (k = 0; k < nn; ++k) m[k] = qj[k] * aj;
        } else if (c->rE == 0) {
            itasc_rt_row_scaled(c, r, m);
            cup[i] = 0.0;
            for (k = 0; k < n; ++k) cup[i] += m[k] * c->up[k];
        } else {
            itasc_rt_row_scaled(c, r, a);
            cup[i] = 0.0;
            for (j = 0; j < n; ++j) {
                const double aj = a[j];
                const double *qj = c->Q + j * n + c->rE;
                if (aj == 0.0) continue;
                cup[i] += aj * c->up[j];
                for (k = 0; k < nn; ++k) m[k] += qj[k] * aj;
            }
        }
        nzm[i] = 0;
        for (k = 0; k < nn; ++k) nzm[i] += m[k] != 0.0;
    }
    for (round = 0;; ++round) {
        int na = 0, changed = 0;
        for (i = 0; i < mk; ++i) {
            double b;
            r = rows[i];
            if (side[i] == 0) continue;
            b = side[i] > 0 ? c->ub[r] : c->lb[r];
            j = c->row_joint[r];
            act[na] = i;
            jrow[na] = j;
            t[na] = b - cup[i];
            wa[na] = c->wr[r];
            dj[na] = 0.0;
            if (j >= 0) {
                const double aj = c->at[(size_t)r * n + j] * c->isw[j];
                dj[na] = c->wr[r] * aj * aj;
            }
            ++na;
        }
        if (!itasc_rt_fast_solve(c, mrow, nn, act, jrow, t, wa, dj, nzm, na, mu, z, &f))
            return 0;
        for (j = 0; j < n; ++j) {
            const double *qj = c->Q + j * n + c->rE;
            double s = c->up[j];
            if (c->rE == 0) {
                s += z[j];
            } else {
                for (k = 0; k < nn; ++k) s += qj[k] * z[k];
            }
            if (!isfinite(s)) return 0;
            ut[j] = s;
        }
        /* every band row on its guessed side? (to rounding) */
        for (i = 0; i < mk; ++i) {
            double v, lo, hi, tol;
            int want;
            if (side[i] == 2) continue;
            r = rows[i];
            v = itasc_rt_row_dot(c, r, ut);
            lo = c->lb[r] > -ITASC_RT_BIG ? c->lb[r] : -INFINITY;
            hi = c->ub[r] < ITASC_RT_BIG ? c->ub[r] : INFINITY;
            tol = 1e-12 * (1.0 + fabs(v));
            want = side[i];
            if (side[i] == 0) want = v > hi + tol ? 1 : v < lo - tol ? -1 : 0;
            else if (side[i] > 0 && v < hi - tol) want = v < lo - tol ? -1 : 0;
            else if (side[i] < 0 && v > lo + tol) want = v > hi + tol ? 1 : 0;
            if (want != side[i]) {
                side[i] = want;
                changed = 1;
            }
        }
        if (!changed) break;
        if (round >= 3) return 0;
    }
    /* the inequalities (hard bounds, met band rows above), widened as the QP has them;
     * where one binds, the active-set step, and the band rows' sides checked again */
    if (!itasc_rt_fast_ineq(c, stage, nn, mk, &f, mrow, act, z, ut)) return 0;
    for (i = 0; i < mk; ++i) {
        double v, lo, hi, tol;
        if (side[i] == 2) continue;
        r = rows[i];
        v = itasc_rt_row_dot(c, r, ut);
        lo = c->lb[r] > -ITASC_RT_BIG ? c->lb[r] : -INFINITY;
        hi = c->ub[r] < ITASC_RT_BIG ? c->ub[r] : INFINITY;
        tol = 1e-12 * (1.0 + fabs(v));
        if ((side[i] == 0 && (v > hi + tol || v < lo - tol)) ||
            (side[i] > 0 && v < hi - tol) || (side[i] < 0 && v > lo + tol))
            return 0;
    }
    for (j = 0; j < n; ++j) {
        c->u[j] = ut[j];
        c->x[j] = ut[j] * c->isw[j];
    }
    return 1;
}

/* One QP of the cascade.  stage < nl: priority level `stage` of the current phase, cost
 * sum w s^2 + mu |u|^2 (c->mu) with rows lb <= A qdot + s <= ub; stage == nl: the final
 * stage, cost |u|^2.  On success c->x holds qdot and c->slack the level's slacks.
 * Returns the DAQP exit flag (> 0 success). */
static int itasc_rt_solve_stage(itasc_rt_t *c, int stage, int *iters) {
    const int n = c->n;
    const int mk = stage < c->nl ? c->nrows[stage] : 0;
    const int *rows = c->rows + (size_t)stage * c->maxk;
    const int nn = n - c->rE;
    const int nv = nn + mk;
    const double sz = stage < c->nl ? 1.0 / sqrt(c->mu) : 1.0;
    int ng = 0, i, j, k, r, flag;
    double *a = c->ha;
    DAQPWorkspace *d = c->daqp;

    if (nv == 0) { /* everything is pinned: u = up */
        for (j = 0; j < n; ++j) c->x[j] = c->up[j] * c->isw[j];
        return EXIT_OPTIMAL;
    }
    if (ITASC_RT_FAST_PATH && itasc_rt_fast_path(c, stage, nn, mk)) {
        itasc_rt_level_slacks(c, stage);
        return EXIT_OPTIMAL;
    }
    /* hard bounds on qdot_j = u_j / sw_j: the rows e_j / sw_j */
    for (j = 0; j < n; ++j) {
        a[j] = c->isw[j];
        ng = itasc_rt_add_row(c, ng, nv, a, j, itasc_rt_bound(c->lo[j]) - c->margin,
                              itasc_rt_bound(c->hi[j]) + c->margin, -1, 0.0, sz, 0);
    }
    /* rows of the levels above that were met: inequalities (met_row_bounds) */
    for (k = 0; k < stage && k < c->nl; ++k) {
        const int *rk = c->rows + (size_t)k * c->maxk;
        for (i = 0; i < c->nrows[k]; ++i) {
            double l, h, v;
            r = rk[i];
            if (!c->pin_ineq[r]) continue;
            itasc_rt_row_scaled(c, r, a);
            v = itasc_rt_row_dot(c, r, c->u);
            itasc_rt_met_row_bounds(c, r, v, &l, &h);
            ng = itasc_rt_add_row(c, ng, nv, a, c->row_joint[r], l, h, -1, 0.0, sz, 0);
        }
    }
    /* this level's rows, each with its slack s_i = ss_i * zeta_i, ss_i = 1 / sqrt(w_i) */
    for (i = 0; i < mk; ++i) {
        r = rows[i];
        itasc_rt_row_scaled(c, r, a);
        ng = itasc_rt_add_row(c, ng, nv, a, c->row_joint[r], itasc_rt_bound(c->lb[r]),
                              itasc_rt_bound(c->ub[r]), i, 1.0 / sqrt(c->wr[r]), sz,
                              c->lb[r] == c->ub[r]);
    }
    c->qp->n = nv;
    c->qp->m = ng;
    c->qp->ms = 0;
    c->qp->H = 0;
    c->qp->f = 0;
    c->qp->A = c->M;
    c->qp->bupper = c->dupper;
    c->qp->blower = c->dlower;
    c->qp->sense = c->sense;
    memset(d, 0, sizeof(*d));
    d->qp = c->qp;
    d->n = nv;
    d->m = ng;
    d->ms = 0;
    d->M = c->M;
    d->dupper = c->dupper;
    d->dlower = c->dlower;
    d->sense = c->sense;
    d->x = c->zeta;
    d->u = c->zeta; /* H = I, f = 0: x = u */
    d->xold = c->xold;
    d->lam = c->lam;
    d->lam_star = c->lam_star;
    d->L = c->L;
    d->D = c->D;
    d->xldl = c->xldl;
    d->zldl = c->zldl;
    d->WS = c->WS;
    d->settings = c->settings;
    d->bnb = 0;
    for (j = 0; j < nv; ++j) c->zeta[j] = 0.0;
    reset_daqp_workspace(d);
#ifdef ITASC_FALLBACK_ONLY
    flag = EXIT_INFEASIBLE; /* test switch: every stage by the primal fallback */
#else
    flag = activate_constraints(d);
#endif
    if (flag >= 0) {
        flag = daqp_ldp(d);
        *iters += d->iterations;
    }
    if (flag >= 0) {
        ldp2qp_solution(d);
        itasc_rt_refine(c, nv, ng);
    } else {
        flag = itasc_rt_fallback(c, stage, nn, nv, ng, sz, iters);
    }
    if (flag < 0) return flag;
    for (j = 0; j < nv; ++j)
        if (!isfinite(c->zeta[j])) return EXIT_INFEASIBLE;
    /* u = up + N z, z = sz zeta */
    for (j = 0; j < n; ++j) {
        double t = c->up[j];
        for (i = 0; i < nn; ++i) t += c->Q[j * n + c->rE + i] * c->zeta[i] * sz;
        c->u[j] = t;
        c->x[j] = t * c->isw[j];
    }
    itasc_rt_level_slacks(c, stage);
    return flag;
}

/* After level `stage` is solved: equality rows and the band rows it could not meet keep
 * the value they reached (pinned equalities, eliminated from the stages below); the band
 * rows it met stay inequalities at their own bounds. Joint rows are pinned first: while
 * no reflection has mixed their joint's column in yet, each costs O(n), and the dense
 * rows pinned after them reflect fewer columns. */
ITASC_RT_FN void itasc_rt_pin_level(itasc_rt_t *c, int stage) {
    const int n = c->n;
    const int *rows = c->rows + (size_t)stage * c->maxk;
    int i, j, r, pass, covered = c->njpin;
    /* joint rows that fix, with those pinned before, every joint: the pinned span is then
     * everything, and none of the level's rows needs a reflection */
    for (j = 0; j < n; ++j) c->iscr[j] = c->jpin[j];
    for (i = 0; i < c->nrows[stage] && covered < n; ++i) {
        r = rows[i];
        j = c->row_joint[r];
        if (j < 0 || c->iscr[j]) continue;
        if (c->lb[r] != c->ub[r] && fabs(c->slack[r]) <= ITASC_RT_MET_TOL) continue;
        if (!(fabs(c->at[(size_t)r * n + j]) > 0.0)) continue;
        c->iscr[j] = 1;
        ++covered;
    }
    if (covered >= n && n > 0) {
        for (j = 0; j < n; ++j) c->jpin[j] = 1;
        c->njpin = n;
        c->rE = n;
    }
    for (pass = 0; pass < 2; ++pass) {
        for (i = 0; i < c->nrows[stage]; ++i) {
            r = rows[i];
            j = c->row_joint[r];
            if ((j >= 0) != (pass == 0)) continue;
            c->pin_ineq[r] = 0;
            if (c->lb[r] != c->ub[r] && fabs(c->slack[r]) <= ITASC_RT_MET_TOL) {
                c->slack[r] = 0.0;
                c->pin_ineq[r] = 1;
                continue;
            }
            if (j >= 0) {
                itasc_rt_pin_joint(c, j, c->at[(size_t)r * n + j] * c->isw[j]);
                continue;
            }
            itasc_rt_row_scaled(c, r, c->ha);
            itasc_rt_pin_equality(c, c->ha);
        }
    }
    itasc_rt_project(c, c->u);
}

/* solve_stage, and once more with the inherited inequalities widened by RETRY_TOL where
 * it fails: DAQP can call a degenerate QP infeasible although the last solution is
 * feasible by construction (the final clip restores the hard bounds) */
ITASC_RT_FN int itasc_rt_solve_level(itasc_rt_t *c, int stage) {
    int flag;
    c->margin = ITASC_RT_FIX_TOL;
    flag = itasc_rt_solve_stage(c, stage, &c->iterations);
    if (flag < 0 && flag != EXIT_ITERLIMIT) {
        c->margin = ITASC_RT_RETRY_TOL;
        flag = itasc_rt_solve_stage(c, stage, &c->iterations);
    }
    return flag;
}

#endif /* ITASC_PART 3 */
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC pop_options
#endif

/* ---- itasc-dsl runtime: the work buffer, its accessors and the safe qdot ------------
 * Hand-written (the codegen/ templates listed in backend/emit.py, RUNTIME_PARTS),
 * instantiated for pinch_grasp.  The QP cascade itself is the kernel (codegen/kernel.c.in),
 * which works on pointers into this buffer (pinch_grasp_bind); the formulation is docs/abi.md,
 * "The QP cascade". */

#define PINCH_GRASP_MAGIC 0x17A5C0DEu

struct pinch_grasp_work_s {
    unsigned magic;
    int phase;             /* keep it second: itasc_dsl.runtime reads it from the buffer */
    int started;           /* 0 until the first accepted step */
    int solved_any;        /* a QP of this step has been solved */
    int last_level;
    int last_constraint;   /* constraint (manifest order) of the worst row of last_level */
    int iterations;
    int exitflag;          /* DAQP exit flag of the last QP solved */
    double t_phase_start;
    double t_last;
    int stepped;           /* a step has been accepted since init: t_step holds its t */
    double t_step;
    double h;              /* time since the previous accepted step (0 if none), capped */
    /* step damping: max w |s| over each level's rows whose A depends on q, at the last
     * step (need, valid in phase need_phase; -1: none) and at this one (need_new) */
    double need[PINCH_GRASP_NL1], need_new[PINCH_GRASP_NL1];
    int need_phase;
    double level_slack[PINCH_GRASP_NL1];
    /* QP data of the current step, from pinch_grasp_data */
    double at[PINCH_GRASP_NV * PINCH_GRASP_NR1]; /* A transposed: row r of A at at[r*NV] */
    double lb[PINCH_GRASP_NR1], ub[PINCH_GRASP_NR1], w[PINCH_GRASP_NR1];
    double lo[PINCH_GRASP_NV], hi[PINCH_GRASP_NV];
    double y[PINCH_GRASP_NY1], cond[PINCH_GRASP_NC1];
    double y0[PINCH_GRASP_NY1];    /* outputs when the current phase started (relative targets) */
    int y0_valid;
    /* the previous accepted step's command and its acceleration (acceleration and jerk
     * limits, rate conditions; 0 after init), the monitors latched in the current phase
     * (0/1), and whether a phase's finish condition has held (status DONE) */
    double qdot_prev[PINCH_GRASP_NV], acc_prev[PINCH_GRASP_NV];
    double mon[PINCH_GRASP_NMON1];
    int finished;
    int rollout_steps;     /* steps the last rollout ran (rollout.c.in) */
    double wq[PINCH_GRASP_NV];         /* joint weights of this step, when parameters (USES_WQ) */
    double sw[PINCH_GRASP_NV], isw[PINCH_GRASP_NV]; /* their square roots and inverses (USES_WQ) */
    double slack[PINCH_GRASP_NR1];     /* found slack of each active row */
    double vrow[PINCH_GRASP_NR1];      /* A qdot of each row at its level's solution */
    int pin_ineq[PINCH_GRASP_NR1];     /* row met by its level: an inequality in the levels below */
    int bstate[PINCH_GRASP_NR1];       /* side of its band a row ended on at its last solve */
    int jpin[PINCH_GRASP_NV];          /* joints fixed by pinned joint rows (this step) */
    /* the rows of each level of the current phase that bound something, at this step
     * (active_rows): level k's are arow[k * MAXK .. k * MAXK + anrows[k]), the kernel's
     * row tables (bind) */
    int arow[PINCH_GRASP_NL1 * PINCH_GRASP_MAXK];
    int anrows[PINCH_GRASP_NL1];
    double qdot_ok[PINCH_GRASP_NV];    /* solution of the last QP that succeeded */
    /* null-space elimination of the pinned equalities, in u = sqrt(Wq) qdot */
    double Q[PINCH_GRASP_NV * PINCH_GRASP_NV]; /* orthonormal; columns 0..rE-1 span the pinned rows */
    double up[PINCH_GRASP_NV], u[PINCH_GRASP_NV];
    double ha[PINCH_GRASP_NV], hb[PINCH_GRASP_NV], hv[PINCH_GRASP_NV];
    int hidx[PINCH_GRASP_NV];          /* nonzeros of a Householder vector */
    int iscr[PINCH_GRASP_NV];
    /* one QP, in the scaled variables zeta */
    double M[PINCH_GRASP_NVMAX * (PINCH_GRASP_NV + PINCH_GRASP_NR1)];
    double dupper[PINCH_GRASP_NV + PINCH_GRASP_NR1], dlower[PINCH_GRASP_NV + PINCH_GRASP_NR1];
    int sense[PINCH_GRASP_NV + PINCH_GRASP_NR1];
    double zeta[PINCH_GRASP_NVMAX], xold[PINCH_GRASP_NVMAX];
    double x[PINCH_GRASP_NV];
    double lam[PINCH_GRASP_NVMAX + 1], lam_star[PINCH_GRASP_NVMAX + 1];
    double D[PINCH_GRASP_NVMAX + 1], xldl[PINCH_GRASP_NVMAX + 1], zldl[PINCH_GRASP_NVMAX + 1];
    int WS[PINCH_GRASP_NVMAX + 1];
    double L[(PINCH_GRASP_NVMAX + 1) * (PINCH_GRASP_NVMAX + 2) / 2];
    /* polishing on DAQP's working set (refine) and the primal fallback */
    double qw[PINCH_GRASP_NVMAX * PINCH_GRASP_NVMAX], lw[PINCH_GRASP_NVMAX * PINCH_GRASP_NVMAX];
    double bw[PINCH_GRASP_NVMAX], zr[PINCH_GRASP_NVMAX], dz[PINCH_GRASP_NVMAX];
    int wsr[PINCH_GRASP_NV + PINCH_GRASP_NR1 + 1], wss[PINCH_GRASP_NVMAX + 1];
    DAQPSettings settings;
    DAQPProblem qp;
    DAQPWorkspace daqp;
    /* CasADi evaluation scratch */
    casadi_int cg_iw[PINCH_GRASP_SZ_IW];
    casadi_real cg_w[PINCH_GRASP_SZ_W];
#if PINCH_GRASP_NU > 0
    pinch_grasp_est_t est; /* the estimator of the uncertainty coordinates (estimator.c.in) */
#endif
};

typedef struct pinch_grasp_work_s pinch_grasp_work_t;

size_t pinch_grasp_work_size(void) { return sizeof(pinch_grasp_work_t); }

/* The kernel's view of this step: the phase's row tables and pointers into w (the buffer
 * may have moved since the last step, so they are set again every time). */
static void pinch_grasp_bind(pinch_grasp_work_t *w, itasc_rt_t *c) {
    c->n = PINCH_GRASP_NV; /* the QP is in qdot: NV entries */
    c->nl = PINCH_GRASP_NLEVELS;
    c->maxk = PINCH_GRASP_MAXK;
    c->iter_cap = PINCH_GRASP_ITER_CAP;
    c->nrows = w->anrows; /* the phase's rows that bound something (active_rows) */
    c->rows = w->arow;
    c->at = w->at;
    c->lb = w->lb;
    c->ub = w->ub;
    c->wr = w->w;
    c->lo = w->lo;
    c->hi = w->hi;
    c->row_joint = pinch_grasp_row_joint;
    c->slack = w->slack;
    c->vrow = w->vrow;
    c->pin_ineq = w->pin_ineq;
    c->bstate = w->bstate;
    c->jpin = w->jpin;
    c->x = w->x;
#if PINCH_GRASP_USES_WQ
    c->sw = w->sw; /* this step's, from p (step) */
    c->isw = w->isw;
#else
    c->sw = pinch_grasp_sw;
    c->isw = pinch_grasp_isw;
#endif
    c->Q = w->Q;
    c->up = w->up;
    c->u = w->u;
    c->ha = w->ha;
    c->hb = w->hb;
    c->hv = w->hv;
    c->hidx = w->hidx;
    c->iscr = w->iscr;
    c->M = w->M;
    c->dupper = w->dupper;
    c->dlower = w->dlower;
    c->sense = w->sense;
    c->zeta = w->zeta;
    c->xold = w->xold;
    c->lam = w->lam;
    c->lam_star = w->lam_star;
    c->D = w->D;
    c->xldl = w->xldl;
    c->zldl = w->zldl;
    c->WS = w->WS;
    c->L = w->L;
    c->qw = w->qw;
    c->lw = w->lw;
    c->bw = w->bw;
    c->zr = w->zr;
    c->dz = w->dz;
    c->wsr = w->wsr;
    c->wss = w->wss;
    c->settings = &w->settings;
    c->qp = &w->qp;
    c->daqp = &w->daqp;
    c->rE = 0;
    c->iterations = 0;
    c->mu = 1.0;
    c->margin = 0.0;
}

int pinch_grasp_init(void *work) {
    pinch_grasp_work_t *w = (pinch_grasp_work_t *)work;
    if (!w) return PINCH_GRASP_NOT_INITIALIZED;
    memset(w, 0, sizeof(*w));
    daqp_default_settings(&w->settings);
    w->settings.primal_tol = ITASC_RT_PRIMAL_TOL;
    w->settings.iter_limit = PINCH_GRASP_ITER_CAP;
    w->settings.zero_tol = ITASC_RT_ZERO_TOL;
    w->magic = PINCH_GRASP_MAGIC;
    w->need_phase = -1;
#if PINCH_GRASP_NU > 0
    pinch_grasp_est_init(&w->est);
#endif
    return PINCH_GRASP_OK;
}

static pinch_grasp_work_t *pinch_grasp_checked(const void *work) {
    pinch_grasp_work_t *w = (pinch_grasp_work_t *)work;
    return (w && w->magic == PINCH_GRASP_MAGIC) ? w : 0;
}

int pinch_grasp_phase(const void *work) {
    const pinch_grasp_work_t *w = pinch_grasp_checked(work);
    return w ? w->phase : -1;
}

double pinch_grasp_phase_start(const void *work) {
    const pinch_grasp_work_t *w = pinch_grasp_checked(work);
    return w ? w->t_phase_start : 0.0;
}

int pinch_grasp_set_phase(void *work, int phase, double t) {
    pinch_grasp_work_t *w = pinch_grasp_checked(work);
    int i;
    if (!w) return PINCH_GRASP_NOT_INITIALIZED;
    if (phase < 0 || phase >= PINCH_GRASP_NPHASES || !isfinite(t)) return PINCH_GRASP_REJECTED_INPUT;
    w->phase = phase;
    w->t_phase_start = t;
    w->t_last = t;
    w->started = 1;
    w->y0_valid = 0; /* the outputs at the first step of the phase */
    for (i = 0; i < PINCH_GRASP_NMON1; ++i) w->mon[i] = 0.0; /* a new phase: nothing latched */
    w->finished = 0;
    return PINCH_GRASP_OK;
}

int pinch_grasp_last_constraint(const void *work) {
    const pinch_grasp_work_t *w = pinch_grasp_checked(work);
    return w ? w->last_constraint : -1;
}

int pinch_grasp_last_level(const void *work) {
    const pinch_grasp_work_t *w = pinch_grasp_checked(work);
    return w ? w->last_level : 0;
}

double pinch_grasp_level_slack(const void *work, int level) {
    const pinch_grasp_work_t *w = pinch_grasp_checked(work);
    if (!w || level < 1 || level > PINCH_GRASP_NLEVELS) return 0.0;
    return w->level_slack[level - 1];
}

int pinch_grasp_solver_exitflag(const void *work) {
    const pinch_grasp_work_t *w = pinch_grasp_checked(work);
    return w ? w->exitflag : 0;
}

int pinch_grasp_iterations(const void *work) {
    const pinch_grasp_work_t *w = pinch_grasp_checked(work);
    return w ? w->iterations : 0;
}

int pinch_grasp_rollout_steps(const void *work) {
    const pinch_grasp_work_t *w = pinch_grasp_checked(work);
    return w ? w->rollout_steps : 0;
}

const char *pinch_grasp_status_name(int status) {
    switch (status) {
    case PINCH_GRASP_OK: return "ok";
    case PINCH_GRASP_RELAXED: return "relaxed";
    case PINCH_GRASP_REJECTED_INPUT: return "rejected_input";
    case PINCH_GRASP_TIME_BACKWARDS: return "time_backwards";
    case PINCH_GRASP_SOLVER_ITERLIMIT: return "solver_iterlimit";
    case PINCH_GRASP_SOLVER_FAILED: return "solver_failed";
    case PINCH_GRASP_NONFINITE_DATA: return "nonfinite_data";
    case PINCH_GRASP_NOT_INITIALIZED: return "not_initialized";
    case PINCH_GRASP_MEASUREMENT_GATED: return "measurement_gated";
    case PINCH_GRASP_MEASUREMENT_LATE: return "measurement_late";
    case PINCH_GRASP_MEASUREMENT_UNUSABLE: return "measurement_unusable";
    case PINCH_GRASP_DONE: return "done";
    default: return "unknown";
    }
}

int pinch_grasp_abi_version(void) { return PINCH_GRASP_ABI_VERSION; }

/* pinch_grasp_build_id() is defined with the tunable values, in the values part (emit.py) */

static int pinch_grasp_all_finite(const double *v, int n) {
    int i;
    for (i = 0; i < n; ++i)
        if (!isfinite(v[i])) return 0;
    return 1;
}

/* q finite and inside every joint's accepted window (a reading beyond it is a fault) */
static int pinch_grasp_q_usable(const double *q) {
    int i;
    if (!q) return 0;
    for (i = 0; i < PINCH_GRASP_NQ; ++i)
        if (!(q[i] >= pinch_grasp_q_accept_lo[i] && q[i] <= pinch_grasp_q_accept_hi[i])) return 0;
    return 1;
}

/* Safe qdot: 0 clipped to the hard bounds at q (p's defaults if p is not usable);
 * 0 for every joint whose bounds are not finite, and everywhere if q is not usable. */
static void pinch_grasp_safe_qdot(pinch_grasp_work_t *w, const double *q, const double *p, double *qdot) {
    int i;
    const casadi_real *arg[PINCH_GRASP_SZ_ARG];
    casadi_real *res[PINCH_GRASP_SZ_RES];
    for (i = 0; i < PINCH_GRASP_NV; ++i) qdot[i] = 0.0;
    if (!pinch_grasp_q_usable(q)) return;
    if (!p || !pinch_grasp_all_finite(p, PINCH_GRASP_NP)) p = pinch_grasp_p_default;
    arg[0] = q;
    arg[1] = p;
    res[0] = w->lo;
    res[1] = w->hi;
#if PINCH_GRASP_NT > 0
    arg[2] = pinch_grasp_tunable; /* the gains, targets and limits (the values part) */
#endif
    if (pinch_grasp_bounds(arg, res, w->cg_iw, w->cg_w, 0)) return;
    for (i = 0; i < PINCH_GRASP_NV; ++i)
        if (isfinite(w->lo[i]) && isfinite(w->hi[i]) && w->lo[i] <= w->hi[i])
            qdot[i] = itasc_rt_clip(0.0, w->lo[i], w->hi[i]);
}

/* ---- the entry points step and outputs (codegen/step.c.in) ---- */

static int pinch_grasp_fail(pinch_grasp_work_t *w, const double *q, const double *p, double *qdot, int status) {
    pinch_grasp_safe_qdot(w, q, p, qdot);
    return status;
}

/* Every active row of the levels above `relaxed` (all levels if 0) against the qdot
 * delivered: a level that met its rows at its own solution meets them here too, but for
 * the widening of the bounds (at most RETRY_TOL) times the row's size. Where rounding broke
 * a later stage (extreme joint weights) it does not, and the highest such level is the
 * step's relaxed level: the status never says OK for a row that is not met. */
static int pinch_grasp_verify(pinch_grasp_work_t *w, const double *qdot, int relaxed) {
    const int ph = w->phase;
    int k, i, j;
    for (k = 0; k < (relaxed ? relaxed - 1 : PINCH_GRASP_NLEVELS); ++k) {
        for (i = 0; i < pinch_grasp_nrows[ph][k]; ++i) {
            const int r = pinch_grasp_rows[ph][k][i];
            const double *a = w->at + (size_t)r * PINCH_GRASP_NV;
            double v = 0.0, size = 0.0, cl;
            if (pinch_grasp_row_joint[r] >= 0) {
                j = pinch_grasp_row_joint[r];
                v = a[j] * qdot[j];
            } else {
                for (j = 0; j < PINCH_GRASP_NV; ++j) v += a[j] * qdot[j];
            }
            cl = v < w->lb[r] ? w->lb[r] : v > w->ub[r] ? w->ub[r] : v;
            if (!(fabs(cl - v) > PINCH_GRASP_RELAX_TOL)) continue;
            for (j = 0; j < PINCH_GRASP_NV; ++j) size += fabs(a[j]);
            if (fabs(cl - v) > PINCH_GRASP_RELAX_TOL + ITASC_RT_RETRY_TOL * size) {
                if (fabs(cl - v) > w->level_slack[k]) w->level_slack[k] = fabs(cl - v);
                w->last_constraint = pinch_grasp_row_constraint[r];
                return k + 1;
            }
        }
    }
    return relaxed;
}

/* Data of this step that no qdot can honour (REJECTED_INPUT, see step): an active row of
 * the current phase whose bounds cross, a joint weight from p outside [WQ_MIN, WQ_MAX].
 * Runtime joint weights pass to the kernel as their square roots (w->sw, w->isw). */
static int pinch_grasp_bad_input(pinch_grasp_work_t *w) {
    int k, i;
    for (k = 0; k < PINCH_GRASP_NLEVELS; ++k)
        for (i = 0; i < pinch_grasp_nrows[w->phase][k]; ++i)
            if (w->lb[pinch_grasp_rows[w->phase][k][i]] > w->ub[pinch_grasp_rows[w->phase][k][i]]) return 1;
#if PINCH_GRASP_USES_WQ
    for (i = 0; i < PINCH_GRASP_NV; ++i) {
        if (!(w->wq[i] >= PINCH_GRASP_WQ_MIN && w->wq[i] <= PINCH_GRASP_WQ_MAX)) return 1;
        w->sw[i] = sqrt(w->wq[i]);
        w->isw[i] = 1.0 / w->sw[i];
    }
#endif
    return 0;
}

/* The rows of the current phase that bound something, the kernel's row tables of this
 * step (bind): a row whose bounds are both absent (|b| >= BIG: a collision pair beyond
 * its activation distance) constrains nothing, so it is left out of every QP of the step,
 * its slack 0 (docs/abi.md); a level with none left is skipped. */
static void pinch_grasp_active_rows(pinch_grasp_work_t *w) {
    int k, i;
    for (k = 0; k < PINCH_GRASP_NLEVELS; ++k) {
        int n = 0;
        for (i = 0; i < pinch_grasp_nrows[w->phase][k]; ++i) {
            const int r = pinch_grasp_rows[w->phase][k][i];
            if (w->lb[r] > -ITASC_RT_BIG || w->ub[r] < ITASC_RT_BIG) {
                w->arow[k * PINCH_GRASP_MAXK + n++] = r;
            } else {
                w->slack[r] = 0.0;
                w->pin_ineq[r] = 0;
            }
        }
        w->anrows[k] = n;
    }
}

int pinch_grasp_step(void *work, double t, const double *q, const double *p, double *qdot, double *y) {
    pinch_grasp_work_t *w = pinch_grasp_checked(work);
    const casadi_real *arg[PINCH_GRASP_SZ_ARG];
    casadi_real *res[PINCH_GRASP_SZ_RES];
    const double *pp = p ? p : pinch_grasp_p_default;
    double tau;
    int k, i, flag, status = PINCH_GRASP_OK, solved = 0, relaxed_level = 0;
    int was_started, was_stepped, was_y0;
    double was_start, was_last, was_h, was_step;
    itasc_rt_t c;

    if (!qdot) return PINCH_GRASP_REJECTED_INPUT;
    if (!w) {
        for (i = 0; i < PINCH_GRASP_NV; ++i) qdot[i] = 0.0;
        return PINCH_GRASP_NOT_INITIALIZED;
    }
    w->iterations = 0;
    w->last_level = 0;
    w->last_constraint = -1;
    if (!isfinite(t) || !pinch_grasp_q_usable(q) || !pinch_grasp_all_finite(pp, PINCH_GRASP_NP))
        return pinch_grasp_fail(w, q, p, qdot, PINCH_GRASP_REJECTED_INPUT);
    if (w->started && t < w->t_last) return pinch_grasp_fail(w, q, p, qdot, PINCH_GRASP_TIME_BACKWARDS);
    /* the clock as it was: a rejection once the data are known (crossed bounds) undoes it */
    was_started = w->started;
    was_stepped = w->stepped;
    was_y0 = w->y0_valid;
    was_start = w->t_phase_start;
    was_last = w->t_last;
    was_h = w->h;
    was_step = w->t_step;
    if (!w->started) {
        w->started = 1;
        w->t_phase_start = t;
    }
    w->t_last = t;
    tau = t - w->t_phase_start;
    /* set_phase moves t_last but is not a step: h counts from the previous step */
    w->h = w->stepped ? itasc_rt_clip(t - w->t_step, 0.0, PINCH_GRASP_STEP_H_MAX) : 0.0;
    w->stepped = 1;
    w->t_step = t;
#if PINCH_GRASP_NU > 0
    /* the uncertainty coordinates and their rates at t (estimator.c.in) */
    if (!pinch_grasp_est_now(&w->est, t, w->cg_iw, w->cg_w))
        return pinch_grasp_fail(w, q, p, qdot, PINCH_GRASP_NONFINITE_DATA);
    arg[PINCH_GRASP_ARG_U] = w->est.u;
#endif

#if PINCH_GRASP_USES_Y0
    if (!w->y0_valid) { /* first step of the program or after set_phase: y0 = y(q) */
        arg[0] = q;
        arg[1] = pp;
#if PINCH_GRASP_NU > 0
        arg[2] = w->est.u;
#endif
#if PINCH_GRASP_USES_TIME
        arg[PINCH_GRASP_OUT_ARG_TAU] = &tau; /* outputs that read `elapsed`, at this step's */
#endif
        res[0] = w->y0;
        res[1] = 0;
        if (pinch_grasp_outputs_cg(arg, res, w->cg_iw, w->cg_w, 0) || !pinch_grasp_all_finite(w->y0, PINCH_GRASP_NY))
            return pinch_grasp_fail(w, q, p, qdot, PINCH_GRASP_NONFINITE_DATA);
        w->y0_valid = 1;
    }
    arg[3] = w->y0;
#endif
#if PINCH_GRASP_USES_MOTION
    arg[PINCH_GRASP_ARG_MOTION] = w->qdot_prev;
    arg[PINCH_GRASP_ARG_MOTION + 1] = w->acc_prev;
    arg[PINCH_GRASP_ARG_MOTION + 2] = &w->h;
#endif
#if PINCH_GRASP_USES_MONITORS
    arg[PINCH_GRASP_ARG_MON] = w->mon;
#endif
#if PINCH_GRASP_NT > 0
    arg[PINCH_GRASP_ARG_T] = pinch_grasp_tunable; /* the gains, targets and limits (the values part) */
#endif
    arg[0] = q;
    arg[1] = pp;
    arg[2] = &tau;
    res[0] = w->at;
    res[1] = w->lb;
    res[2] = w->ub;
    res[3] = w->w;
    res[4] = w->lo;
    res[5] = w->hi;
    res[6] = w->y;
    res[7] = w->cond;
#if PINCH_GRASP_USES_WQ
    res[8] = w->wq;
#endif
    if (pinch_grasp_data(arg, res, w->cg_iw, w->cg_w, 0)) return pinch_grasp_fail(w, q, p, qdot, PINCH_GRASP_NONFINITE_DATA);
    /* the rows of the current phase (the others do not enter the cascade; a joint row's A
     * is a constant, a collision row's (row_joint -2) is made of the distances' gradients
     * and the shapes' Jacobians, checked where they are computed), the hard bounds, the
     * outputs and the transition conditions */
    for (k = 0; k < PINCH_GRASP_NLEVELS; ++k)
        for (i = 0; i < pinch_grasp_nrows[w->phase][k]; ++i) {
            const int r = pinch_grasp_rows[w->phase][k][i];
            if (isnan(w->lb[r]) || isnan(w->ub[r]) || !isfinite(w->w[r]) || !(w->w[r] > 0.0) ||
                (pinch_grasp_row_joint[r] == -1 && !pinch_grasp_all_finite(w->at + (size_t)r * PINCH_GRASP_NV, PINCH_GRASP_NV)))
                return pinch_grasp_fail(w, q, p, qdot, PINCH_GRASP_NONFINITE_DATA);
        }
    if (!pinch_grasp_all_finite(w->lo, PINCH_GRASP_NV) || !pinch_grasp_all_finite(w->hi, PINCH_GRASP_NV) ||
        !pinch_grasp_all_finite(w->y, PINCH_GRASP_NY) || !pinch_grasp_all_finite(w->cond, PINCH_GRASP_NC))
        return pinch_grasp_fail(w, q, p, qdot, PINCH_GRASP_NONFINITE_DATA);
    /* A row whose bounds cross (lower > upper: a band from p upside down) cannot be met by
     * any qdot, and a joint weight from p outside [WQ_MIN, WQ_MAX] (the range check accepts
     * for a compiled one; NaN, 0 and negative ones too) leaves the answer to rounding or
     * has none: the input is rejected and the step undone, where the slacks would say 0. */
    if (pinch_grasp_bad_input(w)) {
        w->started = was_started;
        w->stepped = was_stepped;
        w->y0_valid = was_y0;
        w->t_phase_start = was_start;
        w->t_last = was_last;
        w->h = was_h;
        w->t_step = was_step;
        return pinch_grasp_fail(w, q, p, qdot, PINCH_GRASP_REJECTED_INPUT);
    }

    for (k = 0; k < PINCH_GRASP_NLEVELS; ++k) {
        w->level_slack[k] = 0.0;
        w->need_new[k] = 0.0;
    }
    pinch_grasp_active_rows(w);
    w->solved_any = 0;
    pinch_grasp_bind(w, &c);
    /* start of the cascade: nothing pinned but joints whose bounds coincide */
    itasc_rt_begin(&c);
    for (k = 0; k <= PINCH_GRASP_NLEVELS; ++k) {
        if (k < PINCH_GRASP_NLEVELS && w->anrows[k] == 0) continue;
        c.mu = k < PINCH_GRASP_NLEVELS ? pinch_grasp_level_eps[w->phase][k] : 1.0;
        if (k < PINCH_GRASP_NLEVELS && w->need_phase == w->phase) {
            /* Step damping (docs/abi.md): mu >= STEP_DAMPING h max w |s| over the level's
             * rows whose A depends on q, |s| their slack at the previous step. Without
             * it the step q += h qdot overshoots where an unreachable demand meets a
             * singular direction (the velocity along it grows like w |s| / mu) and the
             * arm chatters at its velocity limits. */
            const double need = PINCH_GRASP_STEP_DAMPING * w->h * w->need[k];
            if (need > c.mu) c.mu = need;
        }
        flag = itasc_rt_solve_level(&c, k);
        w->exitflag = flag;
        if (flag < 0 && k == PINCH_GRASP_NLEVELS && solved) {
            /* The final stage only polishes: it moves qdot by O(EPS) within the set the
             * levels fixed, whose last solution is kept when DAQP declines it. */
            break;
        }
        if (flag < 0) {
            status = flag == EXIT_ITERLIMIT ? PINCH_GRASP_SOLVER_ITERLIMIT : PINCH_GRASP_SOLVER_FAILED;
            w->last_level = k + 1;
            w->last_constraint = -1;
            break;
        }
        for (i = 0; i < PINCH_GRASP_NV; ++i) w->qdot_ok[i] = w->x[i];
        solved = 1;
        w->solved_any = 1;
        if (k < PINCH_GRASP_NLEVELS) {
            double smax = 0.0, need = 0.0;
            int worst = -1;
            for (i = 0; i < w->anrows[k]; ++i) {
                const int r = w->arow[k * PINCH_GRASP_MAXK + i];
                const double s = fabs(w->slack[r]);
                if (pinch_grasp_row_curved[r] && w->w[r] * s > need) need = w->w[r] * s;
            }
            w->need_new[k] = need;
            itasc_rt_pin_level(&c, k);
            for (i = 0; i < w->anrows[k]; ++i) {
                const int r = w->arow[k * PINCH_GRASP_MAXK + i];
                const double s = fabs(w->slack[r]);
                if (s > smax) {
                    smax = s;
                    worst = r;
                }
            }
            w->level_slack[k] = smax;
            if (smax > PINCH_GRASP_RELAX_TOL && !relaxed_level) {
                relaxed_level = k + 1;
                w->last_constraint = pinch_grasp_row_constraint[worst];
            }
        }
    }
    w->iterations = c.iterations;
    /* the slacks of this step damp the next one (in the same phase) */
    for (k = 0; k < PINCH_GRASP_NLEVELS; ++k) w->need[k] = w->need_new[k];
    w->need_phase = w->phase;
    if (solved) {
        for (i = 0; i < PINCH_GRASP_NV; ++i) qdot[i] = itasc_rt_clip(w->qdot_ok[i], w->lo[i], w->hi[i]);
        if (status == PINCH_GRASP_OK) relaxed_level = pinch_grasp_verify(w, qdot, relaxed_level);
    } else {
        pinch_grasp_safe_qdot(w, q, p, qdot);
    }
    if (status == PINCH_GRASP_OK && relaxed_level) {
        status = PINCH_GRASP_RELAXED;
        w->last_level = relaxed_level;
    }
    if (y)
        for (i = 0; i < PINCH_GRASP_NY; ++i) y[i] = w->y[i];
    /* the command of this step, and its acceleration, for the next one */
    for (i = 0; i < PINCH_GRASP_NV; ++i) {
        w->acc_prev[i] = w->h > 0.0 ? (qdot[i] - w->qdot_prev[i]) / w->h : 0.0;
        w->qdot_prev[i] = qdot[i];
    }
    /* monitors latch; the task is done once its phase's finish condition holds */
    for (k = 0; k < PINCH_GRASP_NMON; ++k)
        if (w->cond[pinch_grasp_monitor_cond[k]] > 0.5) w->mon[k] = 1.0;
    if (pinch_grasp_finish[w->phase] >= 0 && w->cond[pinch_grasp_finish[w->phase]] > 0.5) w->finished = 1;
    if (w->finished && (status == PINCH_GRASP_OK || status == PINCH_GRASP_RELAXED)) status = PINCH_GRASP_DONE;

    /* transitions of the current phase, in order; the new phase applies from the next step */
    for (i = 0; i < pinch_grasp_ntrans[w->phase]; ++i) {
        if (w->cond[pinch_grasp_trans[w->phase][i][1]] > 0.5) {
            int j;
            w->phase = pinch_grasp_trans[w->phase][i][0];
            w->t_phase_start = t;
            for (j = 0; j < PINCH_GRASP_NY; ++j) w->y0[j] = w->y[j];
            w->y0_valid = 1;
            for (j = 0; j < PINCH_GRASP_NMON1; ++j) w->mon[j] = 0.0; /* monitors: per phase */
            break;
        }
    }
    return status;
}

int pinch_grasp_outputs(void *work, double t, const double *q, const double *p, double *y, double *dy_dq) {
    pinch_grasp_work_t *w = pinch_grasp_checked(work);
    const casadi_real *arg[PINCH_GRASP_SZ_ARG];
    casadi_real *res[PINCH_GRASP_SZ_RES];
    const double *pp = p ? p : pinch_grasp_p_default;
#if PINCH_GRASP_USES_TIME
    double tau;
#endif
    if (!w) return PINCH_GRASP_NOT_INITIALIZED;
    if (!isfinite(t) || !pinch_grasp_q_usable(q) || !pinch_grasp_all_finite(pp, PINCH_GRASP_NP))
        return PINCH_GRASP_REJECTED_INPUT;
    arg[0] = q;
    arg[1] = pp;
#if PINCH_GRASP_NU > 0
    arg[2] = w->est.u; /* the estimate of the last step (the prior before the first) */
#endif
#if PINCH_GRASP_USES_TIME
    /* outputs that read `elapsed`: at t in the current phase (0 before the first step) */
    tau = w->started ? t - w->t_phase_start : 0.0;
    arg[PINCH_GRASP_OUT_ARG_TAU] = &tau;
#endif
    res[0] = y;
    res[1] = dy_dq;
    if (pinch_grasp_outputs_cg(arg, res, w->cg_iw, w->cg_w, 0)) return PINCH_GRASP_NONFINITE_DATA;
    return PINCH_GRASP_OK;
}
/* ---- the estimator's entry points: measure, estimate, measurement_count (codegen/measure.c.in) ---- */

int pinch_grasp_measure(void *work, int sensor, double t, const double *q, const double *z) {
    pinch_grasp_work_t *w = pinch_grasp_checked(work);
#if PINCH_GRASP_NU > 0 && PINCH_GRASP_NS > 0
    int i, status;
    if (!w) return PINCH_GRASP_NOT_INITIALIZED;
    if (sensor < 0 || sensor >= PINCH_GRASP_NS || !isfinite(t) || !z) return PINCH_GRASP_REJECTED_INPUT;
    for (i = 0; i < pinch_grasp_sensor_nz[sensor]; ++i)
        if (!isfinite(z[i])) return PINCH_GRASP_REJECTED_INPUT;
    if (pinch_grasp_sensor_uses_q[sensor] ? !pinch_grasp_q_usable(q) : (q && !pinch_grasp_all_finite(q, PINCH_GRASP_NQ)))
        return PINCH_GRASP_REJECTED_INPUT;
    status = pinch_grasp_est_measure(&w->est, sensor, t, q, z, w->cg_iw, w->cg_w);
    if (status >= 0 && status < PINCH_GRASP_NFATES) w->est.counts[status] += 1;
    return status;
#else
    (void)sensor;
    (void)t;
    (void)q;
    (void)z;
    return w ? PINCH_GRASP_REJECTED_INPUT : PINCH_GRASP_NOT_INITIALIZED; /* this controller has no sensor */
#endif
}

int pinch_grasp_estimate(const void *work, double *x, double *P) {
    const pinch_grasp_work_t *w = pinch_grasp_checked(work);
    if (!w) return PINCH_GRASP_NOT_INITIALIZED;
#if PINCH_GRASP_NU > 0
    if (x) memcpy(x, w->est.xn, sizeof(w->est.xn));
    if (P) memcpy(P, w->est.Pn, sizeof(w->est.Pn));
#else
    (void)x;
    (void)P;
#endif
    return PINCH_GRASP_OK;
}

int pinch_grasp_measurement_count(const void *work, int status) {
    const pinch_grasp_work_t *w = pinch_grasp_checked(work);
#if PINCH_GRASP_NU > 0
    if (!w || status < 0 || status >= PINCH_GRASP_NFATES) return 0;
    return w->est.counts[status];
#else
    (void)w;
    (void)status;
    return 0;
#endif
}

/* ---- kinematic rollout (codegen/rollout.c.in): many steps in one call ---- */

/* `steps` steps of the ideal kinematic loop (a simulation, a planner's rollout, a test):
 * step k at t0 + k h, then q moved by qdot for h (pinch_grasp_integrate: q += h qdot, bases and
 * ball joints on their manifolds); what the caller asks for is recorded. One call instead
 * of one per step: from Python the loop then costs what it costs in C. A step that returns
 * DONE ends it, recorded but q not moved, as the closed loops of itasc_dsl/sim/ end: the
 * task is finished (and stays so until set_phase). */
int pinch_grasp_rollout(void *work, double t0, double h, int steps, double *q, const double *p,
               double *q_out, double *qdot_out, double *y_out, int *status_out) {
    pinch_grasp_work_t *w = pinch_grasp_checked(work);
    double qdot[PINCH_GRASP_NV], y[PINCH_GRASP_NY1];
    int k, status = PINCH_GRASP_OK;
    if (!w) return PINCH_GRASP_NOT_INITIALIZED;
    w->rollout_steps = 0;
    if (!q || steps < 0 || !isfinite(t0) || !isfinite(h) || h < 0.0) return PINCH_GRASP_REJECTED_INPUT;
    for (k = 0; k < steps; ++k) {
        if (q_out) memcpy(q_out + (size_t)k * PINCH_GRASP_NQ, q, sizeof(double) * PINCH_GRASP_NQ);
        status = pinch_grasp_step(work, t0 + k * h, q, p, qdot, y);
        if (qdot_out) memcpy(qdot_out + (size_t)k * PINCH_GRASP_NV, qdot, sizeof(double) * PINCH_GRASP_NV);
        if (y_out && PINCH_GRASP_NY > 0) memcpy(y_out + (size_t)k * PINCH_GRASP_NY, y, sizeof(double) * PINCH_GRASP_NY);
        if (status_out) status_out[k] = status;
        w->rollout_steps = k + 1;
        if (status == PINCH_GRASP_DONE) break;
        pinch_grasp_integrate(q, qdot, h, q);
    }
    return status;
}

int pinch_grasp_integrate(const double *q, const double *qdot, double h, double *q_next) {
    int i;
    if (!q || !qdot || !q_next || !isfinite(h) || !pinch_grasp_all_finite(q, PINCH_GRASP_NQ) ||
        !pinch_grasp_all_finite(qdot, PINCH_GRASP_NV))
        return PINCH_GRASP_REJECTED_INPUT;
    for (i = 0; i < PINCH_GRASP_NQ; ++i) q_next[i] = q[i] + h * qdot[i];
    return PINCH_GRASP_OK;
}

/* ---- the values part: tunable values and the build id (a recompile after a change of
 * gains, targets, band bounds or limits compiles only this) ---- */
#if defined(__GNUC__)
__attribute__((visibility("hidden")))
#endif
const double pinch_grasp_tunable[37] = {
    1.0, 1.0, 1.0, 1.0, 1.0, -0.1, 0.1, 5.0,
    -1.5707963267948966, -1.5707963267948966, -1.5707963267948966, 5.0, -1.5707963267948966, -1.5707963267948966, -1.5707963267948966, 5.0,
    0.2, 1.0, 0.1, 1.0, 1.0, 1.9199, 1.9199, 2.234,
    2.234, 3.5605, 3.2114, 3.2114, 1.5, 1.5, 1.5, 1.5,
    1.5, 1.5, 1.5, 1.5, 10.0
};
const char *pinch_grasp_build_id(void) { return PINCH_GRASP_BUILD_ID; }
