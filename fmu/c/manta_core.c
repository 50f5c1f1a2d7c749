/* manta FMU core: logging, memory, resource URIs, initialisation and the tick loop.
 *
 * The tick loop mirrors manta/stepping/rates.py and manta/runtime/rng.py exactly, with the
 * C of Sim's runtime for both (manta_schedule.h's `manta_due`, manta_rng.h, copied from
 * manta/runtime/csrc):
 *   - tick n runs the step from t_n = t0 + n dt to t_{n+1};
 *   - a rated input is latched at the start of tick n when its window changes (and at n = 0);
 *   - the step reads noise block n + 1 (block 0 feeds the initial outputs);
 *   - a rated output is published at n = 0 and whenever its window changes, else held.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "manta_api.h"
#include "manta_rng.h"
#include "manta_schedule.h"

#if defined(__GNUC__) && !defined(_WIN32)
#pragma GCC visibility push(hidden)
#endif

void manta_log(manta_instance *m, fmi2Status status, const char *category, const char *fmt, ...) {
    char buf[1024];
    va_list ap;
    if (m == NULL || m->cb.logger == NULL) return;
    if (status == fmi2OK && !m->logging) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    m->cb.logger(m->cb.componentEnvironment, m->name ? m->name : "", status, category, "%s", buf);
}

void *manta_alloc(const fmi2CallbackFunctions *cb, size_t n, size_t size) {
    if (n == 0) n = 1;
    if (cb != NULL && cb->allocateMemory != NULL) return cb->allocateMemory(n, size);
    return calloc(n, size);
}

void manta_free(const fmi2CallbackFunctions *cb, void *p) {
    if (p == NULL) return;
    if (cb != NULL && cb->freeMemory != NULL) {
        cb->freeMemory(p);
    } else {
        free(p);
    }
}

static const char *phase_name(int phase) {
    switch (phase) {
    case MANTA_INSTANTIATED: return "instantiated";
    case MANTA_INIT_MODE: return "initialization mode";
    case MANTA_STEP_COMPLETE: return "step complete";
    case MANTA_TERMINATED: return "terminated";
    case MANTA_EVENT_MODE: return "event mode";
    case MANTA_CONTINUOUS_MODE: return "continuous-time mode";
    default: return "error";
    }
}

/* 1 if `fn` may be called in the current phase; else logs why and returns 0. */
int manta_allowed(manta_instance *m, const char *fn, unsigned phases) {
    if (m == NULL) return 0;
    if (phases & MANTA_PHASE(m->s.phase)) return 1;
    if (m->s.phase == MANTA_ERROR) {
        manta_log(m, fmi2Error, "logStatusError",
                  "%s: the instance is in the error state after an earlier failure; %s.", fn,
                  manta_api_info.leave_error);
    } else {
        manta_log(m, fmi2Error, "logStatusError", "%s is not allowed in the %s state (%s).",
                  fn, phase_name(m->s.phase), manta_api_info.sequence);
    }
    return 0;
}

int manta_real_range(fmi2ValueReference vr, int *index) {
    const manta_model *md = &manta_model_info;
    int r;
    if (vr >= md->n_real) return -1;
    for (r = MANTA_N_RANGES - 1; r >= 0; --r) {
        if (vr >= md->first[r]) {
            *index = (int)(vr - md->first[r]);
            return r;
        }
    }
    return -1;
}

void manta_defaults(manta_instance *m) {
    const manta_model *md = &manta_model_info;
    if (md->nx > 0) memcpy(m->x_start, md->x_start, sizeof(double) * (size_t)md->nx);
    if (md->nu > 0) memcpy(m->u, md->u_start, sizeof(double) * (size_t)md->nu);
    if (md->np > 0) memcpy(m->p, md->p_start, sizeof(double) * (size_t)md->np);
    if (md->nw > 0) memcpy(m->sigma, md->sigma, sizeof(double) * (size_t)md->nw);
    m->s.seed = md->seed_start;
    m->s.noise_enabled = md->noise_enabled_start;
    m->s.t0 = 0.0;
    m->s.n = 0;
    m->s.initialized = 0;
}

static int hex_digit(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* The file path of a resource URI: file:///p, file://localhost/p, file:/p, or a bare path;
 * percent escapes are decoded, spaces kept. Returns NULL for NULL, "" or a non-file URI. */
char *manta_uri_to_path(const fmi2CallbackFunctions *cb, const char *uri) {
    const char *p = uri;
    char *out, *o;
    if (uri == NULL || uri[0] == '\0') return NULL;
    if (strncmp(p, "file://localhost/", 17) == 0) {
        p += 16;
    } else if (strncmp(p, "file:///", 8) == 0) {
        p += 7;
    } else if (strncmp(p, "file:/", 6) == 0) {
        p += 5;
    } else if (strstr(p, "://") != NULL) {
        return NULL;
    }
    out = (char *)manta_alloc(cb, strlen(p) + 1, 1);
    if (out == NULL) return NULL;
    for (o = out; *p; ++p) {
        if (p[0] == '%' && hex_digit(p[1]) >= 0 && hex_digit(p[2]) >= 0) {
            *o++ = (char)(hex_digit(p[1]) * 16 + hex_digit(p[2]));
            p += 2;
        } else {
            *o++ = *p;
        }
    }
    *o = '\0';
    return out;
}

/* out = noise block `block` (sigma * normal(seed, block * nw + j), the instance's sigmas), or
 * zeros when disabled. */
void manta_fill_noise(manta_instance *m, uint64_t block, double *out) {
    const manta_model *md = &manta_model_info;
    if (md->nw == 0) return;
    if (m->s.noise_enabled) {
        manta_rng_block(manta_rng_key((int64_t)m->s.seed), block, md->nw, m->sigma, out);
    } else {
        memset(out, 0, sizeof(double) * (size_t)md->nw);
    }
}

static void fill_noise(manta_instance *m, uint64_t block) { manta_fill_noise(m, block, m->noise); }

/* doStep's noise block `block` into m->noise: as manta_fill_noise, but a channel read only at
 * a rate (md->w_runs, manta.stepping.noise.noise_rates; the 10 Hz GPS's) is drawn only where
 * that rate is due at `block` and keeps its earlier draw otherwise, which no published number,
 * state or derivative depends on (Sim's C runtime draws the same channels). */
void manta_fill_noise_due(manta_instance *m, uint64_t block) {
    const manta_model *md = &manta_model_info;
    uint64_t key, c = block * (uint64_t)md->nw;
    int r, k;
    if (md->nw == 0) return;
    if (!m->s.noise_enabled) {
        memset(m->noise, 0, sizeof(double) * (size_t)md->nw);
        return;
    }
    key = manta_rng_key((int64_t)m->s.seed);
    for (r = 0; r < md->n_w_runs; ++r) {
        const manta_run *run = md->w_runs + r;
        if (run->rate > 0.0 && !manta_due((int64_t)block, md->dt, run->rate)) continue;
        for (k = run->start; k < run->start + run->size; ++k)
            m->noise[k] = m->sigma[k] * manta_rng_normal(key, c + (uint64_t)k);
    }
}

/* Index of the first non-finite entry of v[0..n), or -1. */
static int first_nonfinite(const double *v, int n) {
    int i;
    for (i = 0; i < n; ++i) {
        if (!isfinite(v[i])) return i;
    }
    return -1;
}

static const char *real_name(manta_range r, int i) {
    const manta_model *md = &manta_model_info;
    return md->real_names[md->first[r] + (fmi2ValueReference)i];
}

static int normalize_so3(manta_instance *m) {
    const manta_model *md = &manta_model_info;
    int k, j;
    for (k = 0; k < md->n_so3; ++k) {
        double *q = m->x + md->so3_offsets[k];
        double nrm = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        if (!(nrm >= 1e-9) || !isfinite(nrm)) {
            manta_log(m, fmi2Error, "logStatusError",
                      "initial attitude %s..[4] has norm %g; a quaternion start value needs a "
                      "non-zero finite norm (w, x, y, z), e.g. 1, 0, 0, 0.",
                      real_name(MANTA_START, md->so3_offsets[k]), nrm);
            return 0;
        }
        if (nrm != 1.0) {
            for (j = 0; j < 4; ++j) q[j] /= nrm;
        }
    }
    return 1;
}

/* The tick's arguments (t, x, u, w, p) = (t, x, latched inputs, noise, parameters). */
void manta_bind_args(manta_instance *m, double t, const double *noise) {
    m->t_buf[0] = t;
    m->arg[0] = m->t_buf;
    m->arg[1] = m->x;
    m->arg[2] = m->u_latched;
    m->arg[3] = noise;
    m->arg[4] = m->p;
}

static void bind_args(manta_instance *m, double t) { manta_bind_args(m, t, m->noise); }

/* x = x_start, latch every input, publish outputs(t0, x, u, noise block 0, p). */
int manta_initialize(manta_instance *m) {
    const manta_model *md = &manta_model_info;
    int bad;
    if (md->nx > 0) memcpy(m->x, m->x_start, sizeof(double) * (size_t)md->nx);
    if (!normalize_so3(m)) return 0;
    if (md->nu > 0) memcpy(m->u_latched, m->u, sizeof(double) * (size_t)md->nu);
    m->s.n = 0;
    fill_noise(m, 0);
    bind_args(m, m->s.t0);
    m->res[0] = m->y;
    if (manta_outputs(m->arg, m->res, m->iw, m->work, 0) != 0) {
        manta_log(m, fmi2Error, "logStatusError", "the initial outputs could not be evaluated.");
        return 0;
    }
    bad = first_nonfinite(m->y, md->ny);
    if (bad >= 0) {
        manta_log(m, fmi2Error, "logStatusError",
                  "initial output %s = %g at t = %g is not finite; check the start values and "
                  "parameters.", real_name(MANTA_OUTPUT, bad), m->y[bad], m->s.t0);
        return 0;
    }
    m->s.initialized = 1;
    return 1;
}

/* dst[j] = src[j] for every component due at tick n, run by run (one `due` per run). */
static void copy_due(double *dst, const double *src, const manta_run *runs, int n_runs,
                     uint64_t n, double dt) {
    int r, k;
    for (r = 0; r < n_runs; ++r) {
        const manta_run *run = runs + r;
        if (run->rate > 0.0 && !manta_due((int64_t)n, dt, run->rate)) continue;
        for (k = run->start; k < run->start + run->size; ++k) dst[k] = src[k];
    }
}

static void latch_inputs(manta_instance *m, uint64_t n) {
    const manta_model *md = &manta_model_info;
    copy_due(m->u_latched, m->u, md->u_runs, md->n_u_runs, n, md->dt);
}

static void publish_outputs(manta_instance *m, uint64_t n) {
    const manta_model *md = &manta_model_info;
    copy_due(m->y, m->y_fresh, md->y_runs, md->n_y_runs, n, md->dt);
}

/* One tick; on failure the state stays at the start of the tick. */
static fmi2Status one_tick(manta_instance *m) {
    const manta_model *md = &manta_model_info;
    uint64_t n = m->s.n;
    double t = m->s.t0 + (double)n * md->dt;
    int bad;
    latch_inputs(m, n);
    manta_fill_noise_due(m, n + 1);
    bind_args(m, t);
    m->res[0] = m->x_next;
    m->res[1] = m->y_fresh;
#ifdef MANTA_STEP_DIRECT
    /* casadi's lines of manta_step inlined (fmu/codegen.py): 0 exactly when all is finite */
    if (manta_step_direct(m->t_buf, m->x, m->u_latched, m->noise, m->p, m->x_next,
                          m->y_fresh) == 0.0) {
        goto finite;
    }
#else
    if (manta_step(m->arg, m->res, m->iw, m->work, 0) != 0) {
        manta_log(m, fmi2Error, "logStatusError", "the tick at t = %.17g failed to evaluate.", t);
        return fmi2Error;
    }
#endif
    bad = first_nonfinite(m->x_next, md->nx);
    if (bad >= 0) {
        manta_log(m, fmi2Error, "logStatusError",
                  "the tick from t = %.9g gave a non-finite state %s = %g; the state is kept at "
                  "t = %.9g. Check the inputs and parameters (a diverging model or a too large "
                  "dt = %g s).", t, real_name(MANTA_STATE, bad), m->x_next[bad], t, md->dt);
        return fmi2Error;
    }
    bad = first_nonfinite(m->y_fresh, md->ny);
    if (bad >= 0) {
        manta_log(m, fmi2Error, "logStatusError",
                  "the tick from t = %.9g gave a non-finite output %s = %g; the state is kept "
                  "at t = %.9g.", t, real_name(MANTA_OUTPUT, bad), m->y_fresh[bad], t);
        return fmi2Error;
    }
#ifdef MANTA_STEP_DIRECT
finite:
#endif
    if (md->nx > 0) memcpy(m->x, m->x_next, sizeof(double) * (size_t)md->nx);
    m->s.n = n + 1;
    publish_outputs(m, n + 1);
    return fmi2OK;
}

fmi2Status manta_do_ticks(manta_instance *m, uint64_t k) {
    uint64_t i;
    for (i = 0; i < k; ++i) {
        if (one_tick(m) != fmi2OK) return fmi2Error;
    }
    return fmi2OK;
}

#if defined(__GNUC__) && !defined(_WIN32)
#pragma GCC visibility pop
#endif
