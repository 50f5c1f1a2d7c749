/* manta FMU: model exchange (FMI 2.0 and 3.0), over the co-simulation core's instance.
 *
 * Continuous states are the state components the integrators integrate (manta_me_info.xc:
 * the rigid body, joint coordinates and rates); their derivatives are casadi's code for
 * tick.dynamics (t, x, u, w, p) -> (xdot, x_discrete, y), the function the tick's RK4 stages
 * call. Everything else the tick does happens at time events on the tick grid t_n = t0 + n dt,
 * exactly as Sim orders it within a tick (manta_core.c's one_tick):
 *   at t_{n+1}: the discrete part states take xd_next (computed at t_n from the state then),
 *   the quaternions are renormalised (valuesOfContinuousStatesChanged), the outputs at t_{n+1}
 *   (noise block n + 1) are published for the rated runs due at n + 1; then n = n + 1, the rated
 *   inputs due at n are latched, the noise block n + 1 is drawn, and xd_next computed.
 * Between events, unrated inputs act at once (they are copied to the latched inputs), unrated
 * outputs are evaluated at (t, x with its discrete components xd_next) with noise block n + 1,
 * rated outputs hold their published value. The discrete part is that of the tick's end: Sim's
 * y at t_{n+1} reads x_{n+1} (the biases after tick n's random-walk step) and block n + 1, which
 * is this output's left limit at t_{n+1} (the event then moves on to tick n + 1).
 * Between events the quaternion's norm is kept by its derivative (q' = q (x) [0, w] / 2 keeps
 * |q| constant up to the solver's error); the renormalisation at each tick event removes that
 * drift, as Sim renormalises after each step, and says so through the event information.
 */
#include <math.h>
#include <string.h>

#include "manta_api.h"
#include "manta_schedule.h"

#if defined(__GNUC__) && !defined(_WIN32)
#pragma GCC visibility push(hidden)
#endif

#define P(x) MANTA_PHASE(MANTA_##x)
#define ME_LIVE (P(EVENT_MODE) | P(CONTINUOUS_MODE))

static int is_me(manta_instance *m, const char *fn) {
    if (m == NULL) return 0;
    if (m->s.kind == MANTA_KIND_ME) return 1;
    manta_log(m, fmi2Error, "logStatusError", "%s is a model-exchange function; this instance "
              "is co-simulation (instantiate it as model exchange to call it).", fn);
    return 0;
}

static double tick_time(const manta_instance *m, uint64_t n) {
    return m->s.t0 + (double)n * manta_model_info.dt;
}

/* The time tolerance of a time event at t: a solver stops at it within rounding. */
static double event_tol(double t) { return 1e-9 * manta_model_info.dt + 1e-12 * fabs(t); }

/* Unrated inputs act at once in continuous time: latched = set. */
static void sync_unrated_inputs(manta_instance *m) {
    const manta_model *md = &manta_model_info;
    int r, k;
    for (r = 0; r < md->n_u_runs; ++r) {
        const manta_run *run = md->u_runs + r;
        if (run->rate > 0.0) continue;
        for (k = run->start; k < run->start + run->size; ++k) m->u_latched[k] = m->u[k];
    }
}

void manta_me_values_changed(manta_instance *m, int restored) {
    if (m == NULL) return;
    m->me_valid = 0;
    if (m->me_changed && !restored && (MANTA_PHASE(m->s.phase) & ME_LIVE)) m->s.event_wanted = 1;
    m->me_changed = 0;
    if (restored && m->s.kind == MANTA_KIND_ME &&
        (MANTA_PHASE(m->s.phase) & (ME_LIVE | P(TERMINATED))))
        manta_fill_noise(m, m->s.n + 1, m->noise);
}

/* 1 if y reads the discrete components from xd_next (me_xout): a state with discrete
 * components, once the ticks run (initialization mode has no xd_next yet: y reads x). */
static int reads_next(const manta_instance *m) {
    return manta_me_info.nxc < manta_model_info.nx &&
           (MANTA_PHASE(m->s.phase) & (ME_LIVE | P(TERMINATED)));
}

/* me_xout = x with its discrete components from xd_next (the state at the tick's end). */
static void fill_xout(manta_instance *m) {
    int i;
    for (i = 0; i < manta_model_info.nx; ++i)
        m->me_xout[i] = manta_me_info.is_continuous[i] ? m->x[i] : m->xd_next[i];
}

/* xdot and x_discrete at (t_me, x, u, noise block n + 1, p), y at (t_me, x with xd_next's
 * discrete part, u, block n + 1, p) (see the top of this file), once per change. */
static int evaluate(manta_instance *m, const char *fn) {
    int split = reads_next(m);
    if (m->me_valid & 2) return 1;
    sync_unrated_inputs(m);
    manta_bind_args(m, m->s.t_me, m->noise);
    m->res[0] = m->me_xdot;
    m->res[1] = m->me_xdisc;
    m->res[2] = split ? NULL : m->me_y;
    if (manta_me_info.dynamics(m->arg, m->res, m->iw, m->work, 0) != 0) {
        manta_log(m, fmi2Error, "logStatusError", "%s: the dynamics at t = %.17g failed to "
                  "evaluate.", fn, m->s.t_me);
        return 0;
    }
    if (split) {
        fill_xout(m);
        m->arg[1] = m->me_xout;
        m->res[0] = m->me_y;
        if (manta_outputs(m->arg, m->res, m->iw, m->work, 0) != 0) {
            manta_log(m, fmi2Error, "logStatusError", "%s: the outputs at t = %.17g failed to "
                      "evaluate.", fn, m->s.t_me);
            return 0;
        }
    }
    m->me_valid = 3;
    return 1;
}

/* xdot alone (manta_xdot: the graph's derivative part), for the solver's right-hand side. */
static int evaluate_xdot(manta_instance *m, const char *fn) {
    if (m->me_valid & 1) return 1;
    sync_unrated_inputs(m);
    manta_bind_args(m, m->s.t_me, m->noise);
    m->res[0] = m->me_xdot;
    if (manta_me_info.xdot(m->arg, m->res, m->iw, m->work, 0) != 0) {
        manta_log(m, fmi2Error, "logStatusError", "%s: the derivatives at t = %.17g failed to "
                  "evaluate.", fn, m->s.t_me);
        return 0;
    }
    m->me_valid |= 1;
    return 1;
}

/* The most ticks between two time events: a tick event renormalises the quaternions. */
#define MANTA_ME_MAX_QUIET 4096

static int any_due(const manta_run *runs, int n_runs, uint64_t n) {
    int r;
    for (r = 0; r < n_runs; ++r) {
        if (runs[r].rate > 0.0 && manta_due((int64_t)n, manta_model_info.dt, runs[r].rate))
            return 1;
    }
    return 0;
}

/* The next tick whose event changes something: the next one while noise is drawn or a
 * discrete state moves (xd_next != x), else the next one where a rated run is due. */
static uint64_t next_event_tick(manta_instance *m) {
    const manta_model *md = &manta_model_info;
    uint64_t n = m->s.n, k;
    int i;
    if (m->s.noise_enabled && md->nw > 0) return n + 1;
    for (i = 0; i < md->nx; ++i) {
        if (!manta_me_info.is_continuous[i] && m->xd_next[i] != m->x[i]) return n + 1;
    }
    for (k = n + 1; k < n + MANTA_ME_MAX_QUIET; ++k) {
        if (any_due(md->u_runs, md->n_u_runs, k) || any_due(md->y_runs, md->n_y_runs, k))
            return k;
    }
    return n + MANTA_ME_MAX_QUIET;
}

/* At t_n (after the state and the latch): the noise of tick n and its discrete update. */
static int begin_tick(manta_instance *m, const char *fn) {
    const manta_model *md = &manta_model_info;
    manta_fill_noise(m, m->s.n + 1, m->noise);
    m->me_valid = 0;
    if (!evaluate(m, fn)) return 0;
    if (md->nx > 0) memcpy(m->xd_next, m->me_xdisc, sizeof(double) * (size_t)md->nx);
    if (reads_next(m)) m->me_valid = 1;   /* y reads the new xd_next: evaluated again */
    m->s.n_next = next_event_tick(m);
    return 1;
}

/* After fmi2ExitInitializationMode: x = normalise(x_start), u latched, y the initial outputs
 * (manta_initialize); now in event mode at t0, tick 0 begins. */
fmi2Status manta_me_start(manta_instance *m, const char *fn) {
    m->s.t_me = m->s.t0;
    m->s.n = 0;
    m->s.phase = MANTA_EVENT_MODE;   /* first: begin_tick's outputs are event mode's */
    if (!begin_tick(m, fn)) {
        m->s.phase = MANTA_ERROR;
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status manta_me_set_time(manta_instance *m, const char *fn, double t) {
    if (!is_me(m, fn) || !manta_allowed(m, fn, ME_LIVE)) return fmi2Error;
    if (!isfinite(t)) {
        manta_log(m, fmi2Error, "logStatusError", "%s: time = %g is not finite.", fn, t);
        return fmi2Error;
    }
    if (t < tick_time(m, m->s.n) - event_tol(t)) {
        manta_log(m, fmi2Error, "logStatusError",
                  "%s: time = %.17g is before the last event at t = %.17g; model exchange "
                  "goes forward (restore an FMU state to go back).", fn, t,
                  tick_time(m, m->s.n));
        return fmi2Error;
    }
    m->s.t_me = t;
    m->me_valid = 0;
    return fmi2OK;
}

static int check_n(manta_instance *m, const char *fn, size_t n, const void *p) {
    if (n == (size_t)manta_me_info.nxc && (p != NULL || n == 0)) return 1;
    manta_log(m, fmi2Error, "logStatusError", "%s: nx = %lu, this FMU has %d continuous states.",
              fn, (unsigned long)n, manta_me_info.nxc);
    return 0;
}

fmi2Status manta_me_set_states(manta_instance *m, const char *fn, const double x[], size_t n) {
    size_t i;
    if (!is_me(m, fn) || !manta_allowed(m, fn, ME_LIVE) || !check_n(m, fn, n, x))
        return fmi2Error;
    for (i = 0; i < n; ++i) {
        if (!isfinite(x[i])) {
            manta_log(m, fmi2Error, "logStatusError", "%s: continuous state %lu (%s) = %g is not "
                      "finite; the states are kept.", fn, (unsigned long)i,
                      manta_model_info.real_names[manta_model_info.first[MANTA_STATE] +
                                                  (fmi2ValueReference)manta_me_info.xc[i]],
                      x[i]);
            return fmi2Error;
        }
    }
    for (i = 0; i < n; ++i) m->x[manta_me_info.xc[i]] = x[i];
    m->me_valid = 0;
    return fmi2OK;
}

fmi2Status manta_me_get_states(manta_instance *m, const char *fn, double x[], size_t n) {
    size_t i;
    if (!is_me(m, fn) || !manta_allowed(m, fn, ME_LIVE | P(INIT_MODE) | P(TERMINATED)) ||
        !check_n(m, fn, n, x))
        return fmi2Error;
    if (!manta_ensure_initial(m)) return fmi2Error;
    for (i = 0; i < n; ++i) x[i] = m->x[manta_me_info.xc[i]];
    return fmi2OK;
}

/* In initialization mode the derivatives are those at t0 from the start values (block 1). */
static int ensure_live(manta_instance *m, const char *fn) {
    if (MANTA_PHASE(m->s.phase) & (ME_LIVE | P(TERMINATED))) return 1;
    if (!manta_ensure_initial(m)) return 0;
    m->s.t_me = m->s.t0;
    m->s.n = 0;
    if (!m->me_valid) {
        manta_fill_noise(m, 1, m->noise);
        if (!evaluate(m, fn)) return 0;
    }
    return 1;
}

fmi2Status manta_me_derivatives(manta_instance *m, const char *fn, double dx[], size_t n) {
    size_t i;
    const int *xc = manta_me_info.xc;
    if (!is_me(m, fn) || !manta_allowed(m, fn, ME_LIVE | P(INIT_MODE) | P(TERMINATED)) ||
        !check_n(m, fn, n, dx))
        return fmi2Error;
    if (!ensure_live(m, fn) || !evaluate_xdot(m, fn)) return fmi2Error;
    for (i = 0; i < n; ++i) dx[i] = m->me_xdot[xc[i]];
    return fmi2OK;
}

fmi2Status manta_me_nominals(manta_instance *m, const char *fn, double v[], size_t n) {
    size_t i;
    if (!is_me(m, fn) || !manta_allowed(m, fn, MANTA_ANY_LIVE & ~P(ERROR)) ||
        !check_n(m, fn, n, v))
        return fmi2Error;
    for (i = 0; i < n; ++i) v[i] = 1.0;
    return fmi2OK;
}

int manta_me_der_index(const manta_instance *m, fmi2ValueReference vr) {
    (void)m;
    if (manta_me_info.dynamics == NULL || vr < manta_me_info.first_der) return -1;
    if (vr - manta_me_info.first_der >= (fmi2ValueReference)manta_me_info.nxc) return -1;
    return (int)(vr - manta_me_info.first_der);
}

/* A co-simulation master may read the derivatives too (an observer that reads every variable):
 * those at the current state as the next tick's first RK4 stage sees them: t_n, the inputs it
 * latches, noise block n + 1 (which that tick draws again). Nothing the tick reads is changed:
 * the unrated inputs it copies are those the tick latches anyway. */
static fmi2Status cs_derivative(manta_instance *m, const char *fn, int k, double *value) {
    double t = tick_time(m, m->s.n);
    if (!manta_ensure_initial(m)) return fmi2Error;
    sync_unrated_inputs(m);
    manta_fill_noise(m, m->s.n + 1, m->noise);
    manta_bind_args(m, t, m->noise);
    m->res[0] = m->me_xdot;
    if (manta_me_info.xdot(m->arg, m->res, m->iw, m->work, 0) != 0) {
        manta_log(m, fmi2Error, "logStatusError", "%s: the derivatives at t = %.17g failed to "
                  "evaluate.", fn, t);
        return fmi2Error;
    }
    *value = m->me_xdot[manta_me_info.xc[k]];
    return fmi2OK;
}

fmi2Status manta_me_get_der(manta_instance *m, const char *fn, fmi2ValueReference vr,
                            double *value) {
    int k = manta_me_der_index(m, vr);
    if (k < 0) return manta_unknown_vr(m, fn, vr, "Real"), fmi2Error;
    if (m->s.kind != MANTA_KIND_ME) return cs_derivative(m, fn, k, value);
    if (!ensure_live(m, fn) || !evaluate_xdot(m, fn)) return fmi2Error;
    *value = m->me_xdot[manta_me_info.xc[k]];
    return fmi2OK;
}

/* 1 if output component j is published at a rate (held between events). */
static int output_rated(int j) {
    const manta_model *md = &manta_model_info;
    int r;
    for (r = 0; r < md->n_y_runs; ++r) {
        const manta_run *run = md->y_runs + r;
        if (j >= run->start && j < run->start + run->size) return run->rate > 0.0;
    }
    return 0;
}

fmi2Status manta_me_output(manta_instance *m, const char *fn, int index, double *value) {
    if (!(MANTA_PHASE(m->s.phase) & (ME_LIVE | P(TERMINATED))) || output_rated(index)) {
        *value = m->y[index];   /* initial or held */
        return fmi2OK;
    }
    if (!evaluate(m, fn)) return fmi2Error;
    *value = m->me_y[index];
    return fmi2OK;
}

fmi2Status manta_me_enter_event_mode(manta_instance *m, const char *fn) {
    if (!is_me(m, fn) || !manta_allowed(m, fn, ME_LIVE)) return fmi2Error;
    m->s.phase = MANTA_EVENT_MODE;
    return fmi2OK;
}

fmi2Status manta_me_enter_continuous(manta_instance *m, const char *fn) {
    if (!is_me(m, fn) || !manta_allowed(m, fn, P(EVENT_MODE))) return fmi2Error;
    m->s.phase = MANTA_CONTINUOUS_MODE;
    return fmi2OK;
}

static void renormalise(manta_instance *m, int *changed) {
    const manta_model *md = &manta_model_info;
    int k, j;
    for (k = 0; k < md->n_so3; ++k) {
        double *q = m->x + md->so3_offsets[k];
        double nrm = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        if (nrm > 0.0 && nrm != 1.0) {
            for (j = 0; j < 4; ++j) q[j] /= nrm;
            *changed = 1;
        }
    }
}

/* The tick event at t_{n_next}, in Sim's order (see the top of this file); the ticks skipped
 * since t_n changed nothing (next_event_tick). */
static int tick_event(manta_instance *m, const char *fn, int *changed) {
    const manta_model *md = &manta_model_info;
    uint64_t n = m->s.n_next;
    double t = tick_time(m, n);
    int i, r, k;
    for (i = 0; i < md->nx; ++i) {
        if (!manta_me_info.is_continuous[i]) m->x[i] = m->xd_next[i];
    }
    renormalise(m, changed);
    m->me_valid = 0;   /* evaluated at the importer's time, t within the event tolerance */
    if (!evaluate(m, fn)) return 0;
    for (i = 0; i < md->nx; ++i) {
        if (!isfinite(m->x[i])) {
            manta_log(m, fmi2Error, "logStatusError", "%s: the state %s = %g at t = %.9g is not "
                      "finite.", fn, manta_model_info.real_names[md->first[MANTA_STATE] +
                                                                 (fmi2ValueReference)i],
                      m->x[i], t);
            return 0;
        }
    }
    for (r = 0; r < md->n_y_runs; ++r) {
        const manta_run *run = md->y_runs + r;
        if (run->rate > 0.0 && !manta_due((int64_t)n, md->dt, run->rate)) continue;
        for (k = run->start; k < run->start + run->size; ++k) m->y[k] = m->me_y[k];
    }
    m->s.n = n;
    for (r = 0; r < md->n_u_runs; ++r) {
        const manta_run *run = md->u_runs + r;
        if (run->rate > 0.0 && !manta_due((int64_t)n, md->dt, run->rate)) continue;
        for (k = run->start; k < run->start + run->size; ++k) m->u_latched[k] = m->u[k];
    }
    return begin_tick(m, fn);
}

fmi2Status manta_me_update(manta_instance *m, const char *fn, manta_event_info *info) {
    int changed = 0;
    double next;
    if (!is_me(m, fn) || !manta_allowed(m, fn, P(EVENT_MODE)) || info == NULL)
        return fmi2Error;
    memset(info, 0, sizeof *info);
    if (m->s.event_wanted) {
        /* a changed input or parameter: the next tick boundary at or after now is an event
         * (its discrete update and latch see the new value, as in Sim) */
        double k = ceil((m->s.t_me - m->s.t0) / manta_model_info.dt - 1e-9);
        uint64_t at = k > (double)m->s.n ? (uint64_t)k : m->s.n + 1;
        if (at < m->s.n_next) m->s.n_next = at;
        m->s.event_wanted = 0;
    }
    next = tick_time(m, m->s.n_next);
    if (m->s.t_me >= next - event_tol(next)) {
        if (!tick_event(m, fn, &changed)) {
            m->s.phase = MANTA_ERROR;
            return fmi2Error;
        }
        next = tick_time(m, m->s.n_next);
        /* a solver past the next tick too gets it at once */
        info->new_discrete_states_needed = m->s.t_me >= next - event_tol(next);
    }
    info->values_changed = changed;
    info->next_time_defined = 1;
    info->next_time = next;
    return fmi2OK;
}

fmi2Status manta_me_completed_step(manta_instance *m, const char *fn, int *enter_event,
                                   int *terminate) {
    if (!is_me(m, fn) || !manta_allowed(m, fn, P(CONTINUOUS_MODE))) return fmi2Error;
    if (enter_event) *enter_event = m->s.event_wanted ? 1 : 0;
    if (terminate) *terminate = 0;
    return fmi2OK;
}

/* Knowns: continuous states, unrated inputs (rated ones act only through their latch, at
 * events: 0), tunable parameters. Unknowns: derivatives, outputs (rated: held, 0). */
fmi2Status manta_me_directional(manta_instance *m, const char *fn,
                                const fmi2ValueReference unknowns[], size_t n_unknowns,
                                const fmi2ValueReference knowns[], size_t n_knowns,
                                const double seed[], double sensitivity[]) {
    const manta_model *md = &manta_model_info;
    double *dx = m->me_seed, *du = dx + md->nx, *dp = du + md->nu, *dw = dp + md->np;
    double *sx = m->me_sens, *sy = sx + md->nx;
    size_t i;
    int k, index, range;
    if (!manta_allowed(m, fn, ME_LIVE | P(INIT_MODE))) return fmi2Error;
    if ((n_unknowns && (unknowns == NULL || sensitivity == NULL)) ||
        (n_knowns && (knowns == NULL || seed == NULL)))
        return fmi2Error;
    memset(dx, 0, sizeof(double) * (size_t)(md->nx + md->nu + md->np + md->nw));
    for (i = 0; i < n_knowns; ++i) {
        range = manta_real_range(knowns[i], &index);
        if (!isfinite(seed[i])) {
            manta_log(m, fmi2Error, "logStatusError", "%s: seed %lu is %g; seeds must be "
                      "finite.", fn, (unsigned long)i, seed[i]);
            return fmi2Error;
        }
        if (range == MANTA_STATE && manta_me_info.is_continuous[index]) {
            dx[index] += seed[i];
        } else if (range == MANTA_INPUT) {
            int rated = 0, r;
            for (r = 0; r < md->n_u_runs; ++r) {
                const manta_run *run = md->u_runs + r;
                if (index >= run->start && index < run->start + run->size)
                    rated = run->rate > 0.0;
            }
            if (!rated) du[index] += seed[i];
        } else if (range == MANTA_PARAM) {
            dp[index] += seed[i];
        } else if (range == MANTA_SIGMA) {
            dw[index] += seed[i];
        } else {
            if (range < 0) return manta_unknown_vr(m, fn, knowns[i], "Real"), fmi2Error;
            manta_log(m, fmi2Error, "logStatusError", "%s: known %s is not a continuous state, "
                      "an input or a tunable parameter (the knowns of model exchange: a noise "
                      "sigma is one).", fn,
                      md->real_names[knowns[i]]);
            return fmi2Error;
        }
    }
    for (i = 0; i < n_unknowns; ++i) {
        range = manta_real_range(unknowns[i], &index);
        if (range != MANTA_OUTPUT && manta_me_der_index(m, unknowns[i]) < 0) {
            if (range < 0) return manta_unknown_vr(m, fn, unknowns[i], "Real"), fmi2Error;
            manta_log(m, fmi2Error, "logStatusError", "%s: unknown %s is not a state derivative "
                      "or an output.", fn, md->real_names[unknowns[i]]);
            return fmi2Error;
        }
    }
    if (!ensure_live(m, fn) || !evaluate(m, fn)) return fmi2Error;
    /* the noise of this tick is block n + 1 (initialization: 1, ensure_live): w = sigma z */
    manta_sigma_chain(m, (MANTA_PHASE(m->s.phase) & ME_LIVE) ? m->s.n + 1 : 1, dw);
    /* (t, x, u, w, p, xdot, x_discrete, y, dt, dx, du, dw, dp) -> (dxdot, dx_discrete, dy) */
    manta_bind_args(m, m->s.t_me, m->noise);
    m->arg[5] = m->me_xdot;
    m->arg[6] = m->me_xdisc;
    m->arg[7] = m->me_y;
    m->arg[8] = NULL;
    m->arg[9] = dx;
    m->arg[10] = du;
    m->arg[11] = dw;
    m->arg[12] = dp;
    m->res[0] = sx;
    m->res[1] = NULL;
    m->res[2] = reads_next(m) ? NULL : sy;
    if (manta_me_info.dynamics_fwd(m->arg, m->res, m->iw, m->work, 0) != 0) {
        manta_log(m, fmi2Error, "logStatusError", "%s: the derivative failed to evaluate.", fn);
        return fmi2Error;
    }
    if (reads_next(m)) {   /* dy where y is evaluated: at x with xd_next's discrete part */
        fill_xout(m);
        m->arg[1] = m->me_xout;
        m->res[0] = NULL;
        m->res[2] = sy;
        if (manta_me_info.dynamics_fwd(m->arg, m->res, m->iw, m->work, 0) != 0) {
            manta_log(m, fmi2Error, "logStatusError", "%s: the derivative failed to evaluate.",
                      fn);
            return fmi2Error;
        }
    }
    for (i = 0; i < n_unknowns; ++i) {
        k = manta_me_der_index(m, unknowns[i]);
        if (k >= 0) {
            sensitivity[i] = sx[manta_me_info.xc[k]];
        } else {
            manta_real_range(unknowns[i], &index);
            sensitivity[i] = output_rated(index) ? 0.0 : sy[index];
        }
    }
    return fmi2OK;
}

#if defined(__GNUC__) && !defined(_WIN32)
#pragma GCC visibility pop
#endif
