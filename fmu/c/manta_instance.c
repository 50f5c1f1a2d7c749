/* manta FMU: the instance (allocation, lifecycle, calling sequence, communication steps),
 * shared by the FMI 2.0 and FMI 3.0 wrappers. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "manta_api.h"
#include "manta_tick_derivatives.h"

#if defined(__GNUC__) && !defined(_WIN32)
#pragma GCC visibility push(hidden)
#endif

#define P(x) MANTA_PHASE(MANTA_##x)

/* Logging before an instance exists (instantiation refusals). */
void manta_log_cb(const fmi2CallbackFunctions *cb, const char *name, const char *fmt, ...) {
    char buf[512];
    va_list ap;
    if (cb == NULL || cb->logger == NULL) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    cb->logger(cb->componentEnvironment, name ? name : "", fmi2Error, "logStatusError", "%s",
               buf);
}

static size_t at_least_1(int n) { return n > 0 ? (size_t)n : 1; }

typedef int (*manta_work_fn)(casadi_int *, casadi_int *, casadi_int *, casadi_int *);

/* The largest casadi work sizes over every generated function the instance evaluates. */
static void work_sizes(casadi_int *arg, casadi_int *res, casadi_int *iw, casadi_int *w) {
    static const manta_work_fn fns[] = {manta_step_work, manta_outputs_work,
                                        manta_outputs_fwd_work, manta_outputs_adj_work};
    size_t k;
    *arg = *res = *iw = *w = 0;
    const manta_work_fn me_fns[] = {manta_me_info.dynamics_work, manta_me_info.dynamics_fwd_work,
                                    manta_me_info.xdot_work};
    const size_t n_cs = sizeof fns / sizeof fns[0];
    for (k = 0; k < n_cs + 3; ++k) {
        casadi_int a, r, i, ww;
        manta_work_fn fn = k < n_cs ? fns[k] : me_fns[k - n_cs];
        if (fn == NULL) continue;
        fn(&a, &r, &i, &ww);
        if (a > *arg) *arg = a;
        if (r > *res) *res = r;
        if (i > *iw) *iw = i;
        if (ww > *w) *w = ww;
    }
}

static int allocate_buffers(manta_instance *m) {
    const manta_model *md = &manta_model_info;
    const fmi2CallbackFunctions *cb = &m->cb;
    casadi_int a, r, i, w;
    size_t off = 0;
    work_sizes(&a, &r, &i, &w);
    size_t n_me = 5 * (size_t)md->nx + 2 * (size_t)md->ny + (size_t)md->nu + (size_t)md->np +
                  (size_t)md->nw + 1;
    m->n_vals = 3 * (size_t)md->nx + 2 * (size_t)md->nu + (size_t)md->ny + (size_t)md->np +
                (size_t)md->nw;
    m->vals = (double *)manta_alloc(cb, m->n_vals, sizeof(double));
    m->x_next = (double *)manta_alloc(cb, at_least_1(md->nx), sizeof(double));
    m->y_fresh = (double *)manta_alloc(cb, at_least_1(md->ny), sizeof(double));
    m->noise = (double *)manta_alloc(cb, at_least_1(md->nw), sizeof(double));
    m->t_buf = (double *)manta_alloc(cb, 1, sizeof(double));
    m->arg = (const casadi_real **)manta_alloc(cb, (size_t)a + 11, sizeof(casadi_real *));
    m->res = (casadi_real **)manta_alloc(cb, (size_t)r + 5, sizeof(casadi_real *));
    m->iw = (casadi_int *)manta_alloc(cb, (size_t)i + 1, sizeof(casadi_int));
    m->work = (casadi_real *)manta_alloc(cb, (size_t)w + 1, sizeof(casadi_real));
    m->me_xdot = (double *)manta_alloc(cb, n_me, sizeof(double));
    if (!m->vals || !m->x_next || !m->y_fresh || !m->noise || !m->t_buf || !m->arg || !m->res ||
        !m->iw || !m->work || !m->me_xdot) {
        return 0;
    }
    memset(m->vals, 0, sizeof(double) * m->n_vals);
    memset(m->me_xdot, 0, sizeof(double) * n_me);
    /* me_xdot nx | me_xdisc nx | me_y ny | me_seed nx + nu + np + nw | me_sens nx + ny |
     * me_xout nx */
    m->me_xdisc = m->me_xdot + md->nx;
    m->me_y = m->me_xdisc + md->nx;
    m->me_seed = m->me_y + md->ny;
    m->me_sens = m->me_seed + md->nx + md->nu + md->np + md->nw;
    m->me_xout = m->me_sens + md->nx + md->ny;
    m->x = m->vals + off; off += (size_t)md->nx;
    m->x_start = m->vals + off; off += (size_t)md->nx;
    m->u = m->vals + off; off += (size_t)md->nu;
    m->u_latched = m->vals + off; off += (size_t)md->nu;
    m->y = m->vals + off; off += (size_t)md->ny;
    m->p = m->vals + off; off += (size_t)md->np;
    m->xd_next = m->vals + off; off += (size_t)md->nx;
    m->sigma = m->vals + off;
    return 1;
}

void manta_free_instance(manta_instance *m) {
    fmi2CallbackFunctions cb;
    if (m == NULL) return;
    cb = m->cb;
    manta_free(&cb, m->vals);
    manta_free(&cb, m->x_next);
    manta_free(&cb, m->y_fresh);
    manta_free(&cb, m->noise);
    manta_free(&cb, m->t_buf);
    manta_free(&cb, (void *)m->arg);
    manta_free(&cb, m->res);
    manta_free(&cb, m->iw);
    manta_free(&cb, m->work);
    manta_free(&cb, m->me_xdot);
    manta_free(&cb, m->name);
    manta_free(&cb, m->resource_dir);
    manta_free(&cb, m);
}

/* A new instance, or NULL (logged through `cb`) for an empty name, a wrong GUID or no memory. */
manta_instance *manta_instantiate(const char *fn, const char *name, const char *guid,
                                  const char *resources, const fmi2CallbackFunctions *cb,
                                  int logging) {
    const manta_model *md = &manta_model_info;
    manta_instance *m;
    if (name == NULL || name[0] == '\0') {
        manta_log_cb(cb, name, "%s: the instance name must be a non-empty string.", fn);
        return NULL;
    }
    if (guid == NULL || strcmp(guid, md->guid) != 0) {
        manta_log_cb(cb, name, "%s: wrong GUID %s; this binary belongs to the "
                     "modelDescription.xml with guid %s (the FMU was re-exported or its files "
                     "mixed up).", fn, guid ? guid : "(null)", md->guid);
        return NULL;
    }
    m = (manta_instance *)manta_alloc(cb, 1, sizeof(manta_instance));
    if (m == NULL) {
        manta_log_cb(cb, name, "%s: out of memory.", fn);
        return NULL;
    }
    memset(m, 0, sizeof *m);
    if (cb != NULL) m->cb = *cb;
    m->logging = logging ? 1 : 0;
    m->name = (char *)manta_alloc(cb, strlen(name) + 1, 1);
    if (m->name == NULL || !allocate_buffers(m)) {
        manta_log_cb(cb, name, "%s: out of memory.", fn);
        manta_free_instance(m);
        return NULL;
    }
    strcpy(m->name, name);
    m->resource_dir = manta_uri_to_path(cb, resources);
    manta_defaults(m);
    m->s.phase = MANTA_INSTANTIATED;
    manta_log(m, fmi2OK, "logEvents", "instantiated %s (dt = %g s), resources at '%s'",
              md->model_identifier, md->dt, m->resource_dir ? m->resource_dir : "");
    return m;
}

fmi2Status manta_setup_experiment(manta_instance *m, const char *fn, double start_time) {
    if (!manta_allowed(m, fn, P(INSTANTIATED))) return fmi2Error;
    if (!isfinite(start_time)) {
        manta_log(m, fmi2Error, "logStatusError",
                  "%s: startTime = %g is not finite; pass a finite start time.", fn, start_time);
        return fmi2Error;
    }
    m->s.t0 = start_time;
    m->s.initialized = 0;
    return fmi2OK;
}

fmi2Status manta_enter_initialization(manta_instance *m, const char *fn) {
    if (!manta_allowed(m, fn, P(INSTANTIATED))) return fmi2Error;
    m->s.phase = MANTA_INIT_MODE;
    m->s.initialized = 0;
    return fmi2OK;
}

fmi2Status manta_exit_initialization(manta_instance *m, const char *fn) {
    if (!manta_allowed(m, fn, P(INIT_MODE))) return fmi2Error;
    if (!manta_initialize(m)) {
        m->s.phase = MANTA_ERROR;
        return fmi2Error;
    }
    if (m->s.kind == MANTA_KIND_ME) return manta_me_start(m, fn);
    m->s.phase = MANTA_STEP_COMPLETE;
    return fmi2OK;
}

fmi2Status manta_terminate(manta_instance *m, const char *fn) {
    if (!manta_allowed(m, fn, MANTA_RUNNING)) return fmi2Error;
    m->s.phase = MANTA_TERMINATED;
    return fmi2OK;
}

fmi2Status manta_reset(manta_instance *m, const char *fn) {
    if (!manta_allowed(m, fn, MANTA_ANY_LIVE)) return fmi2Error;
    manta_defaults(m);
    m->s.phase = MANTA_INSTANTIATED;
    return fmi2OK;
}

double manta_time(const manta_instance *m) {
    if (m->s.kind == MANTA_KIND_ME && m->s.phase != MANTA_INSTANTIATED &&
        m->s.phase != MANTA_INIT_MODE)
        return m->s.t_me;
    return m->s.t0 + (double)m->s.n * manta_model_info.dt;
}

/* The most ticks one communication step may run: far beyond any real step, far below 2^63. */
#define MANTA_MAX_STEP_TICKS 1e12

/* Number of ticks in a communication step h, or -1 (logged) if h is not a whole number. */
static long long step_ticks(manta_instance *m, const char *fn, double t, double h) {
    const manta_model *md = &manta_model_info;
    double dt = md->dt, k, tol, now = manta_time(m);
    /* The common call, one tick from exactly where the FMU is: every check below passes. */
    if (h == dt && t == now && isfinite(now)) return 1;
    if (!isfinite(h) || h <= 0.0) {
        manta_log(m, fmi2Error, "logStatusError",
                  "%s: communicationStepSize = %g; it must be a positive multiple of the "
                  "FMU's fixed step dt = %.17g s.", fn, h, dt);
        return -1;
    }
    /* The tolerance grows with |now| (masters sum their step sizes) but never reaches half a
     * tick, so a master can not silently skip or repeat ticks. */
    tol = 1e-6 * dt + 1e-9 * fabs(now);
    if (!(tol <= 0.25 * dt)) tol = 0.25 * dt;   /* fmin(0.25 dt, ...) without a libm call */
    if (h <= tol && isfinite(t) && fabs(t - now) <= tol) {
        /* A master's rounding remainder (OMSimulator ends a run with h ~ 1e-17 s): the FMU is
         * already at t + h within the clock tolerance, so no tick runs. */
        manta_log(m, fmi2OK, "logEvents", "%s: communicationStepSize = %g s is below the clock "
                  "tolerance %g s; no tick run.", fn, h, tol);
        return 0;
    }
    k = floor(h / dt + 0.5);
    if (k > MANTA_MAX_STEP_TICKS) {
        manta_log(m, fmi2Error, "logStatusError",
                  "%s: communicationStepSize = %g s is %.3g ticks of dt = %.17g s, more "
                  "than one call may run (%.0f); step in smaller pieces.", fn, h, k, dt,
                  MANTA_MAX_STEP_TICKS);
        return -1;
    }
    if (k < 1.0 || fabs(k * dt - h) > 1e-9 * h) {
        manta_log(m, fmi2Error, "logStatusError",
                  "%s: communicationStepSize = %.17g s is not a whole number of ticks of "
                  "dt = %.17g s (%.6f ticks); use a multiple of dt such as %.17g s.", fn, h, dt,
                  h / dt, (k < 1.0 ? 1.0 : k) * dt);
        return -1;
    }
    if (!isfinite(t) || !isfinite(now) || !(fabs(t - now) <= tol)) {
        manta_log(m, fmi2Error, "logStatusError",
                  "%s: currentCommunicationPoint = %.17g s but the FMU is at t = %.17g s; "
                  "step from the time of the last step's end (or restore an FMU state).", fn, t,
                  now);
        return -1;
    }
    return (long long)k;
}

fmi2Status manta_do_step(manta_instance *m, const char *fn, double t, double h) {
    long long k;
    if (m != NULL && m->s.kind == MANTA_KIND_ME) {
        manta_log(m, fmi2Error, "logStatusError", "%s: this instance is model exchange; "
                  "integrate it with the derivatives, or instantiate it as co-simulation.", fn);
        return fmi2Error;
    }
    if (!manta_allowed(m, fn, P(STEP_COMPLETE))) return fmi2Error;
    k = step_ticks(m, fn, t, h);
    if (k < 0) return fmi2Error;
    if (manta_do_ticks(m, (uint64_t)k) != fmi2OK) {
        m->s.phase = MANTA_ERROR;
        return fmi2Error;
    }
    return fmi2OK;
}

#if defined(__GNUC__) && !defined(_WIN32)
#pragma GCC visibility pop
#endif
