/* manta FMU: exact partial derivatives of the outputs (both FMI versions).
 *
 * In initialization mode the outputs are the initial outputs
 *     y0 = outputs(t0, normalise(x_start), u, w0, p)
 * and their derivatives with respect to the inputs, the tunable parameters, the noise sigmas
 * (w0 = sigma z0, so dy/dsigma_j = dy/dw_j z0_j with z0 the standard normals of block 0) and the
 * initial state (the `_start` parameters) come from casadi's forward mode (`manta_outputs_fwd`,
 * directional) and reverse mode (`manta_outputs_adj`, adjoint) of the same graph, generated
 * into manta_tick.c; the quaternion normalisation's Jacobian (I - q q^T) / |q| is applied here.
 * After initialization the outputs are those of the last tick, held until the next one:
 * setting an input or a tunable parameter changes no output at the current communication
 * point (the modelDescription says so: no output has a dependency), so those derivatives are
 * exactly 0. Initial states are no longer knowns then, and are refused.
 */
#include <math.h>
#include <string.h>

#include "manta_api.h"
#include "manta_rng.h"
#include "manta_tick_derivatives.h"

#if defined(__GNUC__) && !defined(_WIN32)
#pragma GCC visibility push(hidden)
#endif

#define P(x) MANTA_PHASE(MANTA_##x)

typedef struct {
    double *dx, *du, *dp, *dy, *dw; /* one block: nx + nu + np + ny + nw */
} manta_seeds;

static int alloc_seeds(manta_instance *m, manta_seeds *s) {
    const manta_model *md = &manta_model_info;
    size_t n = (size_t)md->nx + (size_t)md->nu + (size_t)md->np + (size_t)md->ny +
               (size_t)md->nw;
    double *block = (double *)manta_alloc(&m->cb, n ? n : 1, sizeof(double));
    if (block == NULL) return 0;
    memset(block, 0, sizeof(double) * (n ? n : 1));
    s->dx = block;
    s->du = s->dx + md->nx;
    s->dp = s->du + md->nu;
    s->dy = s->dp + md->np;
    s->dw = s->dy + md->ny;
    return 1;
}

/* The vector a known (input, parameter, sigma, initial state) seeds, or NULL. */
static double *known_slot(manta_seeds *s, int range) {
    switch (range) {
    case MANTA_INPUT: return s->du;
    case MANTA_PARAM: return s->dp;
    case MANTA_SIGMA: return s->dw;
    case MANTA_START: return s->dx;
    default: return NULL;
    }
}

/* dw_j <- dw_j z_j, z the standard normals of noise block `block` (0 with the noise off): a
 * seed on sigma_j as one on w_j = sigma_j z_j, and back (the map is diagonal). */
void manta_sigma_chain(const manta_instance *m, uint64_t block, double *dw) {
    const manta_model *md = &manta_model_info;
    uint64_t key = manta_rng_key((int64_t)m->s.seed);
    int j;
    for (j = 0; j < md->nw; ++j)
        dw[j] = m->s.noise_enabled ? dw[j] * manta_rng_normal(key, block * (uint64_t)md->nw + (uint64_t)j)
                                   : 0.0;
}

/* v <- (I - q q^T) v / |q| for each quaternion block of the initial state (symmetric, so the
 * same map serves the forward and the reverse mode). */
static void normalisation_jacobian(const manta_instance *m, double *v) {
    const manta_model *md = &manta_model_info;
    int k, j;
    for (k = 0; k < md->n_so3; ++k) {
        const double *q = m->x_start + md->so3_offsets[k];
        double *d = v + md->so3_offsets[k];
        double nrm = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]), dot = 0.0;
        for (j = 0; j < 4; ++j) dot += q[j] * d[j];
        for (j = 0; j < 4; ++j) d[j] = (d[j] - q[j] * dot / (nrm * nrm)) / nrm;
    }
}

static int check_unknowns(manta_instance *m, const char *fn, const fmi2ValueReference vr[],
                          size_t n) {
    size_t i;
    int index;
    for (i = 0; i < n; ++i) {
        int range = manta_real_range(vr[i], &index);
        if (range < 0) return manta_unknown_vr(m, fn, vr[i], "Real");
        if (range != MANTA_OUTPUT) {
            manta_log(m, fmi2Error, "logStatusError",
                      "%s: unknown %s is not an output; this FMU differentiates its outputs "
                      "(in initialization mode their initial values).", fn,
                      manta_model_info.real_names[vr[i]]);
            return 0;
        }
    }
    return 1;
}

static int check_knowns(manta_instance *m, const char *fn, const fmi2ValueReference vr[],
                        size_t n) {
    size_t i;
    int index;
    for (i = 0; i < n; ++i) {
        int range = manta_real_range(vr[i], &index);
        if (range < 0) return manta_unknown_vr(m, fn, vr[i], "Real");
        if (range == MANTA_START && m->s.phase != MANTA_INIT_MODE) {
            manta_log(m, fmi2Error, "logStatusError",
                      "%s: known %s is an initial state, a known only in initialization mode; "
                      "differentiate with respect to it before %s.", fn,
                      manta_model_info.real_names[vr[i]], manta_api_info.exit_init);
            return 0;
        }
        if (range != MANTA_INPUT && range != MANTA_PARAM && range != MANTA_START &&
            range != MANTA_SIGMA) {
            manta_log(m, fmi2Error, "logStatusError",
                      "%s: known %s is %s; the knowns are inputs, tunable parameters (noise "
                      "sigmas included) and (in initialization mode) initial states.", fn,
                      manta_model_info.real_names[vr[i]],
                      range == MANTA_OUTPUT ? "an output" : "a state (local)");
            return 0;
        }
    }
    return 1;
}

static int finite_all(manta_instance *m, const char *fn, const double v[], size_t n) {
    size_t i;
    for (i = 0; i < n; ++i) {
        if (!isfinite(v[i])) {
            manta_log(m, fmi2Error, "logStatusError",
                      "%s: seed %lu is %g; seeds must be finite.", fn, (unsigned long)i, v[i]);
            return 0;
        }
    }
    return 1;
}

/* Shared checks; 1 if the derivative is to be evaluated, 0 if refused (logged). */
static int prepare(manta_instance *m, const char *fn, const fmi2ValueReference unknowns[],
                   size_t n_unknowns, const fmi2ValueReference knowns[], size_t n_knowns,
                   const double seed[], size_t n_seed, const double sensitivity[]) {
    if (!manta_allowed(m, fn, P(INIT_MODE) | P(STEP_COMPLETE))) return 0;
    if ((n_unknowns > 0 && unknowns == NULL) || (n_knowns > 0 && knowns == NULL) ||
        (n_seed > 0 && seed == NULL) || ((n_unknowns + n_knowns) > 0 && sensitivity == NULL)) {
        manta_log(m, fmi2Error, "logStatusError", "%s: a NULL array was passed.", fn);
        return 0;
    }
    if (!check_unknowns(m, fn, unknowns, n_unknowns) || !check_knowns(m, fn, knowns, n_knowns))
        return 0;
    if (!finite_all(m, fn, seed, n_seed)) return 0;
    return m->s.phase != MANTA_INIT_MODE || manta_ensure_initial(m);
}

/* The nominal arguments of the initial outputs: (t0, x, u, w0, p). */
static void bind_nominal(manta_instance *m) {
    m->t_buf[0] = m->s.t0;
    m->arg[0] = m->t_buf;
    m->arg[1] = m->x;
    m->arg[2] = m->u_latched;
    m->arg[3] = m->noise;
    m->arg[4] = m->p;
    m->arg[5] = NULL; /* the nominal outputs: not needed */
}

/* Forward mode: dy = d outputs / d (x_start, u, p) . seed, read at the unknowns. */
static int forward(manta_instance *m, manta_seeds *s, const fmi2ValueReference unknowns[],
                   size_t n_unknowns, const fmi2ValueReference knowns[], size_t n_knowns,
                   const double seed[], double sensitivity[]) {
    size_t i;
    int index;
    for (i = 0; i < n_knowns; ++i) {
        int range = manta_real_range(knowns[i], &index);
        known_slot(s, range)[index] += seed[i];
    }
    normalisation_jacobian(m, s->dx);
    manta_sigma_chain(m, 0, s->dw);
    bind_nominal(m);
    m->arg[6] = NULL; /* time */
    m->arg[7] = s->dx;
    m->arg[8] = s->du;
    m->arg[9] = s->dw; /* noise, through the sigmas */
    m->arg[10] = s->dp;
    m->res[0] = s->dy;
    if (manta_outputs_fwd(m->arg, m->res, m->iw, m->work, 0) != 0) return 0;
    for (i = 0; i < n_unknowns; ++i) {
        manta_real_range(unknowns[i], &index);
        sensitivity[i] = s->dy[index];
    }
    return 1;
}

/* Reverse mode: seed^T . d outputs / d (x_start, u, p), read at the knowns. */
static int reverse(manta_instance *m, manta_seeds *s, const fmi2ValueReference unknowns[],
                   size_t n_unknowns, const fmi2ValueReference knowns[], size_t n_knowns,
                   const double seed[], double sensitivity[]) {
    size_t i;
    int index;
    for (i = 0; i < n_unknowns; ++i) {
        manta_real_range(unknowns[i], &index);
        s->dy[index] += seed[i];
    }
    bind_nominal(m);
    m->arg[6] = s->dy;
    m->res[0] = NULL; /* time */
    m->res[1] = s->dx;
    m->res[2] = s->du;
    m->res[3] = s->dw; /* noise, then through the sigmas */
    m->res[4] = s->dp;
    if (manta_outputs_adj(m->arg, m->res, m->iw, m->work, 0) != 0) return 0;
    normalisation_jacobian(m, s->dx);
    manta_sigma_chain(m, 0, s->dw);
    for (i = 0; i < n_knowns; ++i) {
        int range = manta_real_range(knowns[i], &index);
        sensitivity[i] = known_slot(s, range)[index];
    }
    return 1;
}

static fmi2Status derivative(manta_instance *m, const char *fn, int adjoint,
                             const fmi2ValueReference unknowns[], size_t n_unknowns,
                             const fmi2ValueReference knowns[], size_t n_knowns,
                             const double seed[], double sensitivity[]) {
    size_t i, n_seed = adjoint ? n_unknowns : n_knowns, n_sens = adjoint ? n_knowns : n_unknowns;
    manta_seeds s;
    int ok;
    if (!prepare(m, fn, unknowns, n_unknowns, knowns, n_knowns, seed, n_seed, sensitivity))
        return fmi2Error;
    if (m->s.phase != MANTA_INIT_MODE) {
        for (i = 0; i < n_sens; ++i) sensitivity[i] = 0.0;
        return fmi2OK;
    }
    if (!alloc_seeds(m, &s)) {
        manta_log(m, fmi2Error, "logStatusError", "%s: out of memory.", fn);
        return fmi2Error;
    }
    ok = (adjoint ? reverse : forward)(m, &s, unknowns, n_unknowns, knowns, n_knowns, seed,
                                       sensitivity);
    manta_free(&m->cb, s.dx);
    if (!ok) manta_log(m, fmi2Error, "logStatusError", "%s: the derivative failed.", fn);
    return ok ? fmi2OK : fmi2Error;
}

fmi2Status manta_directional(manta_instance *m, const char *fn,
                             const fmi2ValueReference unknowns[], size_t n_unknowns,
                             const fmi2ValueReference knowns[], size_t n_knowns,
                             const double seed[], double sensitivity[]) {
    return derivative(m, fn, 0, unknowns, n_unknowns, knowns, n_knowns, seed, sensitivity);
}

fmi2Status manta_adjoint(manta_instance *m, const char *fn,
                         const fmi2ValueReference unknowns[], size_t n_unknowns,
                         const fmi2ValueReference knowns[], size_t n_knowns,
                         const double seed[], double sensitivity[]) {
    return derivative(m, fn, 1, unknowns, n_unknowns, knowns, n_knowns, seed, sensitivity);
}

#if defined(__GNUC__) && !defined(_WIN32)
#pragma GCC visibility pop
#endif
