/* ---- problem constants and tables ---- */
#define PINCH_GRASP_NR 33
#define PINCH_GRASP_NR1 33
#define PINCH_GRASP_NL1 2
#define PINCH_GRASP_NC 3
#define PINCH_GRASP_NC1 3
#define PINCH_GRASP_NY1 21
#define PINCH_GRASP_NVMAX 29
#define PINCH_GRASP_SZ_ARG 4
#define PINCH_GRASP_SZ_RES 8
#define PINCH_GRASP_SZ_IW 1
#define PINCH_GRASP_SZ_W 342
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
#define PINCH_GRASP_EPS 1e-06
#define PINCH_GRASP_FIX_TOL 1e-09
#define PINCH_GRASP_PRIMAL_TOL 1e-09
#define PINCH_GRASP_RELAX_TOL 1e-05
#define PINCH_GRASP_MET_TOL 1e-07
#define PINCH_GRASP_RETRY_TOL 1e-07
#define PINCH_GRASP_DEP_TOL 1e-10
#define PINCH_GRASP_ZERO_TOL 1e-11
#define PINCH_GRASP_BIG 1e+20
#define PINCH_GRASP_STEP_DAMPING 1.0
#define PINCH_GRASP_STEP_H_MAX 1.0
static const double pinch_grasp_p_default[7] = {
    0.55, 0.2, 0.15, 1.0, 0.0, 0.0, 0.0
};
static const double pinch_grasp_wq[PINCH_GRASP_NV] = {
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

/* ---- itasc-dsl runtime: phase machine and lexicographic QP cascade ----------------
 * Hand-written (the codegen/ templates listed in backend/emit.py, RUNTIME_PARTS),
 * instantiated for pinch_grasp.  The formulation is
 * docs/abi.md, "The QP cascade".  Every QP is handed to DAQP as a least-distance
 * problem (min 0.5 |z|^2, H = I) after a diagonal change of variables, so DAQP needs
 * no factorisation and no memory of its own: its workspace points into the caller's
 * work buffer, set up again at every solve (the buffer may be moved between calls). */

#include <math.h>
#include <string.h>
#include <daqp/api.h>
#include <daqp/daqp.h>

#define PINCH_GRASP_MAGIC 0x17A5C0DEu

struct pinch_grasp_work_s {
    unsigned magic;
    int phase;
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
    double mu;             /* damping of the level being solved */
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
    double wq[PINCH_GRASP_NV];         /* joint weights of this step, when parameters (USES_WQ) */
    double slack[PINCH_GRASP_NR1];     /* found slack of each active row */
    double vrow[PINCH_GRASP_NR1];      /* A qdot of each row at its level's solution */
    int pin_ineq[PINCH_GRASP_NR1];     /* row met by its level: an inequality in the levels below */
    /* the rows of each level of the current phase that bound something, at this step
     * (active_rows): level k's are arow[astart[k] .. astart[k + 1]) */
    int arow[PINCH_GRASP_NR1];
    int astart[PINCH_GRASP_NL1 + 1];
    double qdot_ok[PINCH_GRASP_NV];    /* solution of the last QP that succeeded */
    /* null-space elimination of the pinned equalities, in u = sqrt(Wq) qdot */
    double sw[PINCH_GRASP_NV];         /* sqrt of the joint weights */
    double isw[PINCH_GRASP_NV];        /* and their inverses (multiplying beats dividing) */
    double Q[PINCH_GRASP_NV * PINCH_GRASP_NV]; /* orthonormal; columns 0..rE-1 span the pinned rows */
    double up[PINCH_GRASP_NV], u[PINCH_GRASP_NV];
    double margin;             /* widening of the hard bounds and of the met rows above */
    double ha[PINCH_GRASP_NV], hb[PINCH_GRASP_NV], hv[PINCH_GRASP_NV];
    int hidx[PINCH_GRASP_NV];          /* nonzeros of a Householder vector */
    int rE;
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

/* Level k's rows at this step (active_rows, codegen/cascade.c.in), and the i-th of them */
#define pinch_grasp_NROWS(w, k) ((w)->astart[(k) + 1] - (w)->astart[(k)])
#define pinch_grasp_ROW(w, k, i) ((w)->arow[(w)->astart[(k)] + (i)])

size_t pinch_grasp_work_size(void) { return sizeof(pinch_grasp_work_t); }

int pinch_grasp_init(void *work) {
    pinch_grasp_work_t *w = (pinch_grasp_work_t *)work;
    if (!w) return PINCH_GRASP_NOT_INITIALIZED;
    memset(w, 0, sizeof(*w));
    daqp_default_settings(&w->settings);
    w->settings.primal_tol = PINCH_GRASP_PRIMAL_TOL;
    w->settings.iter_limit = PINCH_GRASP_ITER_CAP;
    w->settings.zero_tol = PINCH_GRASP_ZERO_TOL;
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

const char *pinch_grasp_build_id(void) { return PINCH_GRASP_BUILD_ID; }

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

static double pinch_grasp_bound(double b) {
    /* |b| >= BIG (or +-inf) means "no bound"; DAQP's own infinity is 1e30 */
    if (b >= PINCH_GRASP_BIG) return DAQP_INF;
    if (b <= -PINCH_GRASP_BIG) return -DAQP_INF;
    return b;
}

static double pinch_grasp_clip(double v, double lo, double hi) {
    if (isfinite(lo) && v < lo) v = lo;
    if (isfinite(hi) && v > hi) v = hi;
    return v;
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
    if (pinch_grasp_bounds(arg, res, w->cg_iw, w->cg_w, 0)) return;
    for (i = 0; i < PINCH_GRASP_NV; ++i)
        if (isfinite(w->lo[i]) && isfinite(w->hi[i]) && w->lo[i] <= w->hi[i])
            qdot[i] = pinch_grasp_clip(0.0, w->lo[i], w->hi[i]);
}

/* ---- null-space elimination of pinned rows; the primal LDP fallback (codegen/nullspace_ldp.c.in) ---- */

/* The cascade works in scaled joint velocities u = sqrt(Wq) qdot, so that the final
 * stage's cost qdot' Wq qdot is |u|^2.  Rows pinned as equalities by the levels solved so
 * far are eliminated: u = up + N z, where the columns rE..NV-1 of the orthonormal Q span
 * their null space N and up (in the span of the columns 0..rE-1) satisfies them.  Each
 * stage is then a least-distance problem in z (and the level's slacks), with the hard
 * bounds, the rows pinned as inequalities and the level's own rows as general
 * constraints.  Eliminating the equalities (instead of handing DAQP thin bands or
 * dependent equality rows) keeps every QP non-degenerate in them. */

/* Pin row a (in u-space) as an equality: if it is independent of the rows pinned so far,
 * a Householder reflection of the null-space columns turns the first of them into the
 * normalised projection of a, which then joins the pinned span.  A dependent row holds
 * through the others and is skipped. */
static void pinch_grasp_pin_equality(pinch_grasp_work_t *w, const double *a) {
    const int nn = PINCH_GRASP_NV - w->rE;
    double *b = w->hb, *v = w->hv;
    double nb = 0.0, na = 0.0, vv, sg;
    int i, c, k, nz;
    if (nn <= 0) return;
    /* b = N' a, accumulated row by row of Q (contiguous) and skipping the zeros of a
     * (unit rows of the hard bounds, rows of joints a feature does not depend on) */
    for (c = 0; c < nn; ++c) b[c] = 0.0;
    for (i = 0; i < PINCH_GRASP_NV; ++i) {
        const double ai = a[i];
        const double *qi = w->Q + i * PINCH_GRASP_NV + w->rE;
        if (ai == 0.0) continue;
        na += ai * ai;
        for (c = 0; c < nn; ++c) b[c] += qi[c] * ai;
    }
    for (c = 0; c < nn; ++c) nb += b[c] * b[c];
    if (!(nb > PINCH_GRASP_DEP_TOL * PINCH_GRASP_DEP_TOL * na) || !(nb > 0.0)) return;
    nb = sqrt(nb);
    sg = b[0] >= 0.0 ? 1.0 : -1.0;
    for (c = 0; c < nn; ++c) v[c] = b[c];
    v[0] += sg * nb;
    vv = 0.0;
    nz = 0;
    for (c = 0; c < nn; ++c) {
        vv += v[c] * v[c];
        if (v[c] != 0.0) w->hidx[nz++] = c;
    }
    if (vv > 0.0 && 2 * nz < nn) {
        /* sparse v (a joint row, or a row on joints no reflection has mixed yet): the
         * same reflection, touching only v's nonzeros */
        for (i = 0; i < PINCH_GRASP_NV; ++i) {
            double *row = w->Q + i * PINCH_GRASP_NV + w->rE, t = 0.0;
            for (k = 0; k < nz; ++k) t += row[w->hidx[k]] * v[w->hidx[k]];
            t *= 2.0 / vv;
            for (k = 0; k < nz; ++k) row[w->hidx[k]] -= t * v[w->hidx[k]];
        }
    } else if (vv > 0.0) {
        for (i = 0; i < PINCH_GRASP_NV; ++i) {
            double *row = w->Q + i * PINCH_GRASP_NV + w->rE, t = 0.0;
            for (c = 0; c < nn; ++c) t += row[c] * v[c];
            t *= 2.0 / vv;
            for (c = 0; c < nn; ++c) row[c] -= t * v[c];
        }
    }
    ++w->rE;
}

/* up = projection of u onto the pinned span (u satisfies every pinned equality) */
static void pinch_grasp_project(pinch_grasp_work_t *w, const double *u) {
    double *t = w->hb; /* t = Q_E' u, then up = Q_E t; both passes along rows of Q */
    int i, c;
    for (c = 0; c < w->rE; ++c) t[c] = 0.0;
    for (i = 0; i < PINCH_GRASP_NV; ++i) {
        const double *qi = w->Q + i * PINCH_GRASP_NV;
        const double ui = u[i];
        if (ui == 0.0) continue;
        for (c = 0; c < w->rE; ++c) t[c] += qi[c] * ui;
    }
    for (i = 0; i < PINCH_GRASP_NV; ++i) {
        const double *qi = w->Q + i * PINCH_GRASP_NV;
        double v = 0.0;
        for (c = 0; c < w->rE; ++c) v += t[c] * qi[c];
        w->up[i] = v;
    }
}

/* Append a general constraint lo <= g' u + (slack) <= hi, u = up + N z, to the QP in the
 * scaled variables zeta = [z / sz, s_i / ss]; `a` is the row in u-space (unit >= 0: the
 * row is a[unit] e_unit, a hard bound).  A row without a component in the free
 * directions is dropped (it is fixed by the pinned rows). */
static int pinch_grasp_add_row(pinch_grasp_work_t *w, int ng, int nv, const double *a, int unit, double lo,
                      double hi, int slack_col, double ss, double sz, int equality) {
    const int nn = PINCH_GRASP_NV - w->rE;
    double *row = w->M + (size_t)ng * nv;
    double off = 0.0, nr = 0.0, na = 0.0, nz = 0.0;
    int i, c;
    if (unit >= 0) { /* the same sums with their only nonzero term */
        const double aj = a[unit];
        const double *qj = w->Q + unit * PINCH_GRASP_NV + w->rE;
        off = aj * w->up[unit];
        na = aj * aj;
        for (c = 0; c < nn; ++c) row[c] = aj * qj[c];
    } else {
        /* row = N' a, accumulated along rows of Q (contiguous), skipping the zeros of a */
        for (c = 0; c < nn; ++c) row[c] = 0.0;
        for (i = 0; i < PINCH_GRASP_NV; ++i) {
            const double ai = a[i];
            const double *qi = w->Q + i * PINCH_GRASP_NV + w->rE;
            if (ai == 0.0) continue;
            off += ai * w->up[i];
            na += ai * ai;
            for (c = 0; c < nn; ++c) row[c] += ai * qi[c];
        }
    }
    for (c = 0; c < nn; ++c) nz += row[c] * row[c];
    /* A row (nearly) inside the pinned span is fixed by the pinned rows: its free part is
     * rounding noise, which normalising would blow up into a spurious constraint. */
    if (!(nz > PINCH_GRASP_DEP_TOL * PINCH_GRASP_DEP_TOL * na))
        for (c = 0; c < nn; ++c) row[c] = 0.0;
    for (c = 0; c < nn; ++c) {
        const double t = row[c] * sz;
        row[c] = t;
        nr += t * t;
    }
    for (c = nn; c < nv; ++c) row[c] = 0.0;
    if (slack_col >= 0) { /* the zeros before it add nothing to nr */
        row[nn + slack_col] = ss;
        nr += ss * ss;
    }
    if (!(nr > 0.0)) return ng;
    nr = 1.0 / sqrt(nr); /* unit-norm rows: DAQP's tolerances are then relative */
    for (c = 0; c < nn; ++c) row[c] *= nr;
    if (slack_col >= 0) row[nn + slack_col] *= nr;
    lo = lo <= -DAQP_INF ? -DAQP_INF : (lo - off) * nr;
    hi = hi >= DAQP_INF ? DAQP_INF : (hi - off) * nr;
    w->dlower[ng] = lo;
    w->dupper[ng] = hi;
    w->sense[ng] = equality ? (ACTIVE + IMMUTABLE) : 0;
    return ng + 1;
}

/* Orthogonal factorisation of the working-set rows M_W = L Qw (rows ws[0..na-1] of M;
 * Qw's rows orthonormal, Gram-Schmidt applied twice; L lower triangular, row-major with
 * stride nv), for rows from..na-1, those before being factored already.  Returns 0 if a
 * row is (nearly) dependent on those before it. */
static int pinch_grasp_ws_factor(pinch_grasp_work_t *w, int nv, const int *ws, int from, int na) {
    double *qw = w->qw, *lw = w->lw;
    int i, j, k, pass;
    for (i = from; i < na; ++i) {
        const double *m = w->M + (size_t)ws[i] * nv;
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
        if (!(nr > PINCH_GRASP_DEP_TOL)) return 0;
        lw[(size_t)i * nv + i] = nr;
        for (j = 0; j < nv; ++j) qi[j] /= nr;
    }
    return 1;
}

/* Does zeta meet every row of the stage's LDP to PRIMAL_TOL (rows are unit norm)? */
static int pinch_grasp_ldp_feasible(const pinch_grasp_work_t *w, int nv, int ng, const double *z) {
    int i, j;
    for (i = 0; i < ng; ++i) {
        const double *m = w->M + (size_t)i * nv;
        double v = 0.0;
        for (j = 0; j < nv; ++j) v += m[j] * z[j];
        if (!isfinite(v) || v < w->dlower[i] - PINCH_GRASP_PRIMAL_TOL || v > w->dupper[i] + PINCH_GRASP_PRIMAL_TOL)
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
static void pinch_grasp_refine(pinch_grasp_work_t *w, int nv, int ng) {
    const DAQPWorkspace *d = &w->daqp;
    const int na = d->n_active;
    double *r = w->bw, *z = w->zr, *dz = w->dz, moved = 0.0, last_step = INFINITY;
    int i, j, k, pass;
    if (na <= 0 || na > nv) return;
    for (i = 0; i < na; ++i) {
        const int ri = d->WS[i];
        if (ri < 0 || ri >= ng || !(w->D[i] > 0.0)) return;
        w->wsr[i] = ri;
    }
    for (j = 0; j < nv; ++j) z[j] = w->zeta[j];
    for (pass = 0; pass < 3; ++pass) {
        double step = 0.0, zmax = 0.0;
        for (i = 0; i < na; ++i) {
            const int ri = w->wsr[i];
            const double *m = w->M + (size_t)ri * nv;
            double v = (w->sense[ri] & LOWER) ? w->dlower[ri] : w->dupper[ri];
            if (!(fabs(v) < DAQP_INF)) return;
            for (j = 0; j < nv; ++j) v -= m[j] * z[j];
            r[i] = v;
        }
        /* (L D L') l = r: L unit lower triangular, row i packed from i (i + 1) / 2 */
        for (i = 0; i < na; ++i)
            for (k = 0; k < i; ++k) r[i] -= w->L[i * (i + 1) / 2 + k] * r[k];
        for (i = 0; i < na; ++i) r[i] /= w->D[i];
        for (k = na - 1; k > 0; --k) { /* L' l = ., by columns of L' (rows of L) */
            const double *lk = w->L + k * (k + 1) / 2, rk = r[k];
            for (i = 0; i < k; ++i) r[i] -= lk[i] * rk;
        }
        for (j = 0; j < nv; ++j) dz[j] = 0.0;
        for (i = 0; i < na; ++i) { /* dz = M_W' l, along the rows of M */
            const double *m = w->M + (size_t)w->wsr[i] * nv, li = r[i];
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
    if (moved <= PINCH_GRASP_PRIMAL_TOL || pinch_grasp_ldp_feasible(w, nv, ng, z))
        for (j = 0; j < nv; ++j) w->zeta[j] = z[j];
}

/* Primal active-set method for the stage's LDP, min |zeta|^2 over lo <= M zeta <= hi,
 * started at w->zeta, which meets every row (each stage inherits a feasible point from the
 * one before).  It is the fallback where DAQP, a dual method, calls such a stage
 * infeasible: that verdict is then always wrong, and comes from near-degenerate working
 * sets at a saturated level.  The working set's factorisation is extended by one row per
 * added constraint (O(nv na)) and refactored from the dropped row on (O(nv na^2) at
 * most).  Iterations: at most 3 nv + 20 (and ITER_CAP); every spec's stages need fewer
 * than 30 (tests: 25 at most per step, all stages together).  Returns EXIT_OPTIMAL,
 * EXIT_ITERLIMIT, or EXIT_INFEASIBLE where rounding makes a row that must join the
 * working set dependent on it; w->zeta holds the last iterate, feasible throughout. */
static int pinch_grasp_primal_ldp(pinch_grasp_work_t *w, int nv, int ng, int *iters) {
    double *z = w->zeta, *pdir = w->zr, *c = w->bw;
    int *ws = w->wsr, *side = w->wss;
    int na = 0, it, i, j, k;
    int pass;
    /* start: the equality rows, then the rows z meets with equality, while independent */
    for (pass = 0; pass < 2; ++pass)
        for (i = 0; i < ng; ++i) {
            const double *m = w->M + (size_t)i * nv;
            const int eq = (w->sense[i] & IMMUTABLE) != 0;
            double v = 0.0;
            int sd = 0;
            if (eq != (pass == 0) || na >= nv) continue;
            for (j = 0; j < nv; ++j) v += m[j] * z[j];
            if (eq) sd = -1;
            else if (w->dlower[i] > -DAQP_INF && v <= w->dlower[i] + PINCH_GRASP_ZERO_TOL) sd = -1;
            else if (w->dupper[i] < DAQP_INF && v >= w->dupper[i] - PINCH_GRASP_ZERO_TOL) sd = 1;
            if (!sd) continue;
            ws[na] = i;
            side[na] = eq ? 0 : sd;
            if (pinch_grasp_ws_factor(w, nv, ws, na, na + 1)) ++na;
        }
    const int cap = 3 * nv + 20 < PINCH_GRASP_ITER_CAP ? 3 * nv + 20 : PINCH_GRASP_ITER_CAP;
    for (it = 0; it < cap; ++it) {
        double alpha = 1.0, pn = 0.0, zn = 0.0;
        int block = -1, bside = 0;
        ++*iters;
        /* step to the minimum on the working set: pdir = -(z projected onto null(M_W)) */
        for (i = 0; i < na; ++i) {
            const double *qi = w->qw + (size_t)i * nv;
            double t = 0.0;
            for (j = 0; j < nv; ++j) t += qi[j] * z[j];
            c[i] = t;
        }
        for (j = 0; j < nv; ++j) {
            double t = z[j];
            for (i = 0; i < na; ++i) t -= c[i] * w->qw[(size_t)i * nv + j];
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
                for (k = i + 1; k < na; ++k) c[i] -= w->lw[(size_t)k * nv + i] * c[k];
                c[i] /= w->lw[(size_t)i * nv + i];
            }
            for (i = 0; i < na; ++i) {
                const double bad = side[i] < 0 ? -c[i] : side[i] > 0 ? c[i] : 0.0;
                if (bad > worst + 1e-12 * (1.0 + fabs(c[i]))) {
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
            if (!pinch_grasp_ws_factor(w, nv, ws, drop, na)) return EXIT_INFEASIBLE;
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
        const double widen = (it + 1) * 1e-15;
        for (i = 0; i < ng; ++i) {
            const double *m = w->M + (size_t)i * nv;
            double v = 0.0, dv = 0.0, t;
            for (k = 0; k < na; ++k)
                if (ws[k] == i) break;
            if (k < na) continue;
            for (j = 0; j < nv; ++j) {
                v += m[j] * z[j];
                dv += m[j] * pdir[j];
            }
            if (dv > 1e-14 && w->dupper[i] < DAQP_INF) {
                t = (w->dupper[i] + widen - v) / dv;
                if (t < alpha) { alpha = t > 0.0 ? t : 0.0; block = i; bside = 1; }
            } else if (dv < -1e-14 && w->dlower[i] > -DAQP_INF) {
                t = (w->dlower[i] - widen - v) / dv;
                if (t < alpha) { alpha = t > 0.0 ? t : 0.0; block = i; bside = -1; }
            }
        }
        for (j = 0; j < nv; ++j) z[j] += alpha * pdir[j];
        if (block >= 0 && na < nv) {
            ws[na] = block;
            side[na] = bside;
            /* a blocking row has a component along pdir, in the null space of W: it is
             * independent of W unless rounding says otherwise */
            if (!pinch_grasp_ws_factor(w, nv, ws, na, na + 1)) return EXIT_INFEASIBLE;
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
static int pinch_grasp_fallback(pinch_grasp_work_t *w, int stage, int nn, int nv, int ng, double sz, int *iters) {
    const int mk = nv - nn;
    int i, j, r;
    for (i = 0; i < nn; ++i) {
        double t = 0.0;
        for (j = 0; j < PINCH_GRASP_NV; ++j) t += w->Q[j * PINCH_GRASP_NV + w->rE + i] * (w->u[j] - w->up[j]);
        w->zeta[i] = t / sz;
    }
    for (i = 0; i < mk; ++i) {
        double v = 0.0, cl;
        r = pinch_grasp_ROW(w, stage, i);
        for (j = 0; j < PINCH_GRASP_NV; ++j) v += w->at[(size_t)r * PINCH_GRASP_NV + j] * w->isw[j] * w->u[j];
        cl = v < w->lb[r] ? w->lb[r] : v > w->ub[r] ? w->ub[r] : v;
        w->zeta[nn + i] = (cl - v) * sqrt(w->w[r]);
    }
    for (i = 0; i < ng; ++i) {
        const double *m = w->M + (size_t)i * nv;
        double v = 0.0;
        for (j = 0; j < nv; ++j) v += m[j] * w->zeta[j];
        if (!isfinite(v) || v < w->dlower[i] - PINCH_GRASP_RETRY_TOL || v > w->dupper[i] + PINCH_GRASP_RETRY_TOL)
            return EXIT_INFEASIBLE;
        if (w->sense[i] & IMMUTABLE) {
            w->dlower[i] = w->dupper[i] = v; /* slack rows: exact by construction */
            continue;
        }
        if (v < w->dlower[i]) w->dlower[i] = v;
        if (v > w->dupper[i]) w->dupper[i] = v;
    }
    return pinch_grasp_primal_ldp(w, nv, ng, iters);
}

/* ---- the QP cascade: level slacks, the fast path, DAQP stages, pinning a level (codegen/cascade.c.in) ---- */

/* The rows of the current phase that bound something: a row whose bounds are both absent
 * (|b| >= BIG) constrains nothing -- a collision pair beyond its activation distance --
 * so it is left out of every QP of this step, its slack 0 (docs/abi.md). */
static void pinch_grasp_active_rows(pinch_grasp_work_t *w) {
    int k, i, n = 0;
    for (k = 0; k < PINCH_GRASP_NLEVELS; ++k) {
        w->astart[k] = n;
        for (i = 0; i < pinch_grasp_nrows[w->phase][k]; ++i) {
            const int r = pinch_grasp_rows[w->phase][k][i];
            if (w->lb[r] > -PINCH_GRASP_BIG || w->ub[r] < PINCH_GRASP_BIG) {
                w->arow[n++] = r;
            } else {
                w->slack[r] = 0.0;
                w->pin_ineq[r] = 0;
            }
        }
    }
    w->astart[PINCH_GRASP_NLEVELS] = n;
}

/* Bounds [l, h] of a band row r of a level above that was met, as a stage inherits it:
 * its own bounds widened to hold its value v at the last solution, with a margin (a row
 * met only to FIX_TOL would otherwise sit exactly on its bound, where DAQP may call the QP
 * infeasible). */
static void pinch_grasp_met_row_bounds(const pinch_grasp_work_t *w, int r, double v, double *l, double *h) {
    *l = pinch_grasp_bound(w->lb[r]) - w->margin;
    *h = pinch_grasp_bound(w->ub[r]) + w->margin;
    if (*l > -DAQP_INF && v - w->margin < *l) *l = v - w->margin;
    if (*h < DAQP_INF && v + w->margin > *h) *h = v + w->margin;
}

/* Slacks of the level's rows from the qdot found (w->x), s = clip(v, lb, ub) - v with
 * v = A qdot: consistent with qdot to rounding, where DAQP's own s is only as accurate as
 * the solve. */
static void pinch_grasp_level_slacks(pinch_grasp_work_t *w, int stage) {
    const int mk = stage < PINCH_GRASP_NLEVELS ? pinch_grasp_NROWS(w, stage) : 0;
    int i, j, r;
    for (i = 0; i < mk; ++i) {
        double v = 0.0, c;
        r = pinch_grasp_ROW(w, stage, i);
        for (j = 0; j < PINCH_GRASP_NV; ++j) v += w->at[(size_t)r * PINCH_GRASP_NV + j] * w->x[j];
        c = v;
        if (c < w->lb[r]) c = w->lb[r];
        if (c > w->ub[r]) c = w->ub[r];
        w->slack[r] = c - v;
        w->vrow[r] = v;
    }
}

/* Fast path of a stage whose own rows are all equalities (a final stage has none): its
 * minimiser without the inequalities (hard bounds, the met band rows above), where that
 * meets them all, is the QP's solution (the QP is strictly convex, so a feasible
 * unconstrained minimiser is the constrained one) and DAQP is not needed. In u = up + N z
 * (|u|^2 = |up|^2 + |z|^2): min sum w (m'z - c)^2 + mu |z|^2, m = N' a~, c = b - a~' up,
 * a~ = a / sqrt(Wq), by the normal equations (sum w m m' + mu I) z = sum w c m, factored
 * by Cholesky (mu >= EPS keeps them positive definite; their condition number is at most
 * about 1 + max w |m|^2 / mu). Returns 1 with w->u and w->x set, 0 to solve it by DAQP. */
#if defined(ITASC_FALLBACK_ONLY) || defined(ITASC_NO_FAST_PATH)
#define pinch_grasp_FAST_PATH 0 /* test switches: every stage through DAQP (or the fallback) */
#else
#define pinch_grasp_FAST_PATH 1
#endif
static int pinch_grasp_fast_path(pinch_grasp_work_t *w, int stage, int nn, int mk) {
    const double mu = stage < PINCH_GRASP_NLEVELS ? w->mu : 1.0;
    double *G = w->qw, *g = w->bw, *m = w->dz, *z = w->zr, *ut = w->hv, *a = w->ha;
    int i, j, c, e, r, k;
    for (i = 0; i < mk; ++i) {
        r = pinch_grasp_ROW(w, stage, i);
        if (w->lb[r] != w->ub[r] || !(fabs(w->lb[r]) < PINCH_GRASP_BIG)) return 0;
    }
    for (c = 0; c < nn * nn && mk > 0; ++c) G[c] = 0.0;
    for (c = 0; c < nn; ++c) g[c] = 0.0;
    for (i = 0; i < mk; ++i) {
        double cc, ww;
        r = pinch_grasp_ROW(w, stage, i);
        ww = w->w[r];
        cc = w->lb[r];
        for (j = 0; j < PINCH_GRASP_NV; ++j) {
            a[j] = w->at[(size_t)r * PINCH_GRASP_NV + j] * w->isw[j];
            cc -= a[j] * w->up[j];
        }
        /* m = N' a~ along the rows of Q, skipping the zeros of a~ (a joint row has one) */
        for (c = 0; c < nn; ++c) m[c] = 0.0;
        for (j = 0; j < PINCH_GRASP_NV; ++j) {
            const double aj = a[j];
            const double *qj = w->Q + j * PINCH_GRASP_NV + w->rE;
            if (aj == 0.0) continue;
            for (c = 0; c < nn; ++c) m[c] += qj[c] * aj;
        }
        for (c = 0; c < nn; ++c) {
            const double wm = ww * m[c];
            for (e = 0; e <= c; ++e) G[c * nn + e] += wm * m[e];
            g[c] += wm * cc;
        }
    }
    /* G = L L' in place (lower triangle), then L L' z = g; with no rows of its own (the
     * final stage) G = mu I and g = 0, so z = 0 */
    for (c = 0; c < nn && mk == 0; ++c) z[c] = 0.0;
    for (c = 0; c < nn && mk > 0; ++c) {
        double dgl = G[c * nn + c] + mu;
        for (k = 0; k < c; ++k) dgl -= G[c * nn + k] * G[c * nn + k];
        if (!(dgl > 0.0) || !isfinite(dgl)) return 0;
        dgl = sqrt(dgl);
        G[c * nn + c] = dgl;
        for (e = c + 1; e < nn; ++e) {
            double t = G[e * nn + c];
            for (k = 0; k < c; ++k) t -= G[e * nn + k] * G[c * nn + k];
            G[e * nn + c] = t / dgl;
        }
    }
    for (c = 0; c < nn && mk > 0; ++c) {
        double t = g[c];
        for (k = 0; k < c; ++k) t -= G[c * nn + k] * z[k];
        z[c] = t / G[c * nn + c];
    }
    for (c = nn - 1; c >= 0 && mk > 0; --c) {
        double t = z[c];
        for (k = c + 1; k < nn; ++k) t -= G[k * nn + c] * z[k];
        z[c] = t / G[c * nn + c];
    }
    for (j = 0; j < PINCH_GRASP_NV; ++j) {
        const double *qj = w->Q + j * PINCH_GRASP_NV + w->rE;
        double t = w->up[j];
        for (c = 0; c < nn && mk > 0; ++c) t += qj[c] * z[c];
        if (!isfinite(t)) return 0;
        ut[j] = t;
    }
    /* the inequalities, widened as the QP has them (solve_stage) */
    for (j = 0; j < PINCH_GRASP_NV; ++j) {
        const double x = ut[j] * w->isw[j];
        if (!(x >= pinch_grasp_bound(w->lo[j]) - w->margin && x <= pinch_grasp_bound(w->hi[j]) + w->margin))
            return 0;
    }
    for (k = 0; k < stage && k < PINCH_GRASP_NLEVELS; ++k) {
        for (i = 0; i < pinch_grasp_NROWS(w, k); ++i) {
            double l, h, v = 0.0, vn = 0.0;
            r = pinch_grasp_ROW(w, k, i);
            if (!w->pin_ineq[r]) continue;
            for (j = 0; j < PINCH_GRASP_NV; ++j) {
                const double aj = w->at[(size_t)r * PINCH_GRASP_NV + j] * w->isw[j];
                v += aj * w->u[j];
                vn += aj * ut[j];
            }
            pinch_grasp_met_row_bounds(w, r, v, &l, &h);
            if (!(vn >= l && vn <= h)) return 0;
        }
    }
    for (j = 0; j < PINCH_GRASP_NV; ++j) {
        w->u[j] = ut[j];
        w->x[j] = ut[j] * w->isw[j];
    }
    return 1;
}

/* One QP of the cascade.  stage < NLEVELS: priority level `stage` of the current phase,
 * cost sum w s^2 + mu |u|^2 (w->mu) with rows lb <= A qdot + s <= ub; stage == NLEVELS: the
 * final stage, cost |u|^2.  On success w->x holds qdot and w->slack the level's slacks.
 * Returns the DAQP exit flag (> 0 success). */
static int pinch_grasp_solve_stage(pinch_grasp_work_t *w, int stage, int *iters) {
    const int mk = stage < PINCH_GRASP_NLEVELS ? pinch_grasp_NROWS(w, stage) : 0;
    const int nn = PINCH_GRASP_NV - w->rE;
    const int nv = nn + mk;
    const double sz = stage < PINCH_GRASP_NLEVELS ? 1.0 / sqrt(w->mu) : 1.0;
    int ng = 0, i, j, k, r, flag;
    double *a = w->ha;
    DAQPWorkspace *d = &w->daqp;

    if (nv == 0) { /* everything is pinned: u = up */
        for (j = 0; j < PINCH_GRASP_NV; ++j) w->x[j] = w->up[j] * w->isw[j];
        return EXIT_OPTIMAL;
    }
    if (pinch_grasp_FAST_PATH && pinch_grasp_fast_path(w, stage, nn, mk)) {
        pinch_grasp_level_slacks(w, stage);
        return EXIT_OPTIMAL;
    }
    /* hard bounds on qdot_j = u_j / sw_j: the rows e_j / sw_j */
    for (j = 0; j < PINCH_GRASP_NV; ++j) {
        a[j] = w->isw[j];
        ng = pinch_grasp_add_row(w, ng, nv, a, j, pinch_grasp_bound(w->lo[j]) - w->margin,
                        pinch_grasp_bound(w->hi[j]) + w->margin, -1, 0.0, sz, 0);
    }
    /* rows of the levels above that were met: inequalities (met_row_bounds) */
    for (k = 0; k < stage && k < PINCH_GRASP_NLEVELS; ++k) {
        for (i = 0; i < pinch_grasp_NROWS(w, k); ++i) {
            double l, h, v;
            r = pinch_grasp_ROW(w, k, i);
            if (!w->pin_ineq[r]) continue;
            for (j = 0, v = 0.0; j < PINCH_GRASP_NV; ++j) {
                a[j] = w->at[(size_t)r * PINCH_GRASP_NV + j] * w->isw[j];
                v += a[j] * w->u[j];
            }
            pinch_grasp_met_row_bounds(w, r, v, &l, &h);
            ng = pinch_grasp_add_row(w, ng, nv, a, -1, l, h, -1, 0.0, sz, 0);
        }
    }
    /* this level's rows, each with its slack s_i = ss_i * zeta_i, ss_i = 1 / sqrt(w_i) */
    for (i = 0; i < mk; ++i) {
        r = pinch_grasp_ROW(w, stage, i);
        for (j = 0; j < PINCH_GRASP_NV; ++j) a[j] = w->at[(size_t)r * PINCH_GRASP_NV + j] * w->isw[j];
        ng = pinch_grasp_add_row(w, ng, nv, a, -1, pinch_grasp_bound(w->lb[r]), pinch_grasp_bound(w->ub[r]), i,
                        1.0 / sqrt(w->w[r]), sz, w->lb[r] == w->ub[r]);
    }
    w->qp.n = nv;
    w->qp.m = ng;
    w->qp.ms = 0;
    w->qp.H = 0;
    w->qp.f = 0;
    w->qp.A = w->M;
    w->qp.bupper = w->dupper;
    w->qp.blower = w->dlower;
    w->qp.sense = w->sense;
    memset(d, 0, sizeof(*d));
    d->qp = &w->qp;
    d->n = nv;
    d->m = ng;
    d->ms = 0;
    d->M = w->M;
    d->dupper = w->dupper;
    d->dlower = w->dlower;
    d->sense = w->sense;
    d->x = w->zeta;
    d->u = w->zeta; /* H = I, f = 0: x = u */
    d->xold = w->xold;
    d->lam = w->lam;
    d->lam_star = w->lam_star;
    d->L = w->L;
    d->D = w->D;
    d->xldl = w->xldl;
    d->zldl = w->zldl;
    d->WS = w->WS;
    d->settings = &w->settings;
    d->bnb = 0;
    for (j = 0; j < nv; ++j) w->zeta[j] = 0.0;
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
        pinch_grasp_refine(w, nv, ng);
    } else {
        flag = pinch_grasp_fallback(w, stage, nn, nv, ng, sz, iters);
    }
    if (flag < 0) return flag;
    if (!pinch_grasp_all_finite(w->zeta, nv)) return EXIT_INFEASIBLE;
    /* u = up + N z, z = sz zeta */
    for (j = 0; j < PINCH_GRASP_NV; ++j) {
        double t = w->up[j];
        for (i = 0; i < nn; ++i) t += w->Q[j * PINCH_GRASP_NV + w->rE + i] * w->zeta[i] * sz;
        w->u[j] = t;
        w->x[j] = t * w->isw[j];
    }
    pinch_grasp_level_slacks(w, stage);
    return flag;
}

/* After level `stage` is solved: equality rows and the band rows it could not meet keep
 * the value they reached (pinned equalities, eliminated from the stages below); the band
 * rows it met stay inequalities at their own bounds. */
static void pinch_grasp_pin_level(pinch_grasp_work_t *w, int stage) {
    int i, j, r;
    for (i = 0; i < pinch_grasp_NROWS(w, stage); ++i) {
        r = pinch_grasp_ROW(w, stage, i);
        w->pin_ineq[r] = 0;
        if (w->lb[r] != w->ub[r] && fabs(w->slack[r]) <= PINCH_GRASP_MET_TOL) {
            w->slack[r] = 0.0;
            w->pin_ineq[r] = 1;
            continue;
        }
        for (j = 0; j < PINCH_GRASP_NV; ++j) w->ha[j] = w->at[(size_t)r * PINCH_GRASP_NV + j] * w->isw[j];
        pinch_grasp_pin_equality(w, w->ha);
    }
    pinch_grasp_project(w, w->u);
}

/* solve_stage, and once more with the inherited inequalities widened by RETRY_TOL where
 * it fails: DAQP can call a degenerate QP infeasible although the last solution is
 * feasible by construction (the final clip restores the hard bounds) */
static int pinch_grasp_solve_level(pinch_grasp_work_t *w, int stage) {
    int flag;
    w->margin = PINCH_GRASP_FIX_TOL;
    flag = pinch_grasp_solve_stage(w, stage, &w->iterations);
    if (flag < 0 && flag != EXIT_ITERLIMIT) {
        w->margin = PINCH_GRASP_RETRY_TOL;
        flag = pinch_grasp_solve_stage(w, stage, &w->iterations);
    }
    return flag;
}

/* ---- the entry points step and outputs (codegen/step.c.in) ---- */

static int pinch_grasp_fail(pinch_grasp_work_t *w, const double *q, const double *p, double *qdot, int status) {
    pinch_grasp_safe_qdot(w, q, p, qdot);
    return status;
}

int pinch_grasp_step(void *work, double t, const double *q, const double *p, double *qdot, double *y) {
    pinch_grasp_work_t *w = pinch_grasp_checked(work);
    const casadi_real *arg[PINCH_GRASP_SZ_ARG];
    casadi_real *res[PINCH_GRASP_SZ_RES];
    const double *pp = p ? p : pinch_grasp_p_default;
    double tau;
    int k, i, flag, status = PINCH_GRASP_OK, solved = 0, relaxed_level = 0;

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
    if (!w->started) {
        w->started = 1;
        w->t_phase_start = t;
    }
    w->t_last = t;
    tau = t - w->t_phase_start;
    /* set_phase moves t_last but is not a step: h counts from the previous step */
    w->h = w->stepped ? pinch_grasp_clip(t - w->t_step, 0.0, PINCH_GRASP_STEP_H_MAX) : 0.0;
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
#if PINCH_GRASP_USES_WQ
    for (i = 0; i < PINCH_GRASP_NV; ++i) /* joint weights read from parameters: finite, > 0 */
        if (!isfinite(w->wq[i]) || !(w->wq[i] > 0.0))
            return pinch_grasp_fail(w, q, p, qdot, PINCH_GRASP_NONFINITE_DATA);
#endif
    for (i = 0; i < PINCH_GRASP_NR; ++i)
        if (isnan(w->lb[i]) || isnan(w->ub[i]) || !isfinite(w->w[i]) || !(w->w[i] > 0.0))
            return pinch_grasp_fail(w, q, p, qdot, PINCH_GRASP_NONFINITE_DATA);
    if (!pinch_grasp_all_finite(w->at, PINCH_GRASP_NV * PINCH_GRASP_NR) || !pinch_grasp_all_finite(w->lo, PINCH_GRASP_NV) ||
        !pinch_grasp_all_finite(w->hi, PINCH_GRASP_NV) || !pinch_grasp_all_finite(w->y, PINCH_GRASP_NY) ||
        !pinch_grasp_all_finite(w->cond, PINCH_GRASP_NC))
        return pinch_grasp_fail(w, q, p, qdot, PINCH_GRASP_NONFINITE_DATA);

    for (k = 0; k < PINCH_GRASP_NLEVELS; ++k) {
        w->level_slack[k] = 0.0;
        w->need_new[k] = 0.0;
    }
    pinch_grasp_active_rows(w);
    w->solved_any = 0;
    /* start of the cascade: nothing pinned but joints whose bounds coincide */
    w->rE = 0;
    for (i = 0; i < PINCH_GRASP_NV * PINCH_GRASP_NV; ++i) w->Q[i] = 0.0;
    for (i = 0; i < PINCH_GRASP_NV; ++i) {
        w->Q[i * PINCH_GRASP_NV + i] = 1.0;
        w->sw[i] = sqrt(PINCH_GRASP_USES_WQ ? w->wq[i] : pinch_grasp_wq[i]);
        w->isw[i] = 1.0 / w->sw[i];
        /* the first stage's start point (see fallback): 0 clipped to the bounds */
        w->u[i] = pinch_grasp_clip(0.0, w->lo[i], w->hi[i]) * w->sw[i];
    }
    for (i = 0; i < PINCH_GRASP_NV; ++i) {
        if (w->lo[i] == w->hi[i]) {
            int j;
            for (j = 0; j < PINCH_GRASP_NV; ++j) w->ha[j] = (i == j) ? 1.0 : 0.0;
            w->u[i] = w->lo[i] * w->sw[i];
            pinch_grasp_pin_equality(w, w->ha);
        }
    }
    pinch_grasp_project(w, w->u);
    for (k = 0; k <= PINCH_GRASP_NLEVELS; ++k) {
        if (k < PINCH_GRASP_NLEVELS && pinch_grasp_NROWS(w, k) == 0) continue;
        w->mu = k < PINCH_GRASP_NLEVELS ? pinch_grasp_level_eps[w->phase][k] : 1.0;
        if (k < PINCH_GRASP_NLEVELS && w->need_phase == w->phase) {
            /* Step damping (docs/abi.md): mu >= STEP_DAMPING h max w |s| over the level's
             * rows whose A depends on q, |s| their slack at the previous step. Without
             * it the step q += h qdot overshoots where an unreachable demand meets a
             * singular direction (the velocity along it grows like w |s| / mu) and the
             * arm chatters at its velocity limits. */
            const double need = PINCH_GRASP_STEP_DAMPING * w->h * w->need[k];
            if (need > w->mu) w->mu = need;
        }
        flag = pinch_grasp_solve_level(w, k);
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
            for (i = 0; i < pinch_grasp_NROWS(w, k); ++i) {
                const int r = pinch_grasp_ROW(w, k, i);
                const double s = fabs(w->slack[r]);
                if (pinch_grasp_row_curved[r] && w->w[r] * s > need) need = w->w[r] * s;
            }
            w->need_new[k] = need;
            pinch_grasp_pin_level(w, k);
            for (i = 0; i < pinch_grasp_NROWS(w, k); ++i) {
                const int r = pinch_grasp_ROW(w, k, i);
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
    /* the slacks of this step damp the next one (in the same phase) */
    for (k = 0; k < PINCH_GRASP_NLEVELS; ++k) w->need[k] = w->need_new[k];
    w->need_phase = w->phase;
    if (status == PINCH_GRASP_OK && relaxed_level) {
        status = PINCH_GRASP_RELAXED;
        w->last_level = relaxed_level;
    }
    if (solved) {
        for (i = 0; i < PINCH_GRASP_NV; ++i) qdot[i] = pinch_grasp_clip(w->qdot_ok[i], w->lo[i], w->hi[i]);
    } else {
        pinch_grasp_safe_qdot(w, q, p, qdot);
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

int pinch_grasp_integrate(const double *q, const double *qdot, double h, double *q_next) {
    int i;
    if (!q || !qdot || !q_next || !isfinite(h) || !pinch_grasp_all_finite(q, PINCH_GRASP_NQ) ||
        !pinch_grasp_all_finite(qdot, PINCH_GRASP_NV))
        return PINCH_GRASP_REJECTED_INPUT;
    for (i = 0; i < PINCH_GRASP_NQ; ++i) q_next[i] = q[i] + h * qdot[i];
    return PINCH_GRASP_OK;
}
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC pop_options
#endif
