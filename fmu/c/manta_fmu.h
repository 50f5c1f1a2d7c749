/* manta FMI 2.0 Co-Simulation wrapper: the model table, the instance and internal helpers.
 *
 * The wrapper is model-independent: everything a model adds lives in the generated
 * manta_model.c (the table `manta_model_info`) and manta_tick.c (casadi's code for the tick).
 * No mutable global state: every value lives in a manta_instance.
 */
#ifndef MANTA_FMU_H
#define MANTA_FMU_H

#include <stddef.h>
#include <stdint.h>

#include "manta_tick_config.h"
#include "fmi2Functions.h"
#include "manta_tick.h"

/* fmpy's copy of fmi2Functions.h always expands fmi2FullName(name) to `name`; restore the
 * standard's `FMI2_FUNCTION_PREFIX ## name` so a static-link build gets prefixed entry points
 * with either header. */
#ifdef FMI2_FUNCTION_PREFIX
#undef fmi2FullName
#define fmi2FullName(name) MANTA_CAT(FMI2_FUNCTION_PREFIX, name)
#endif

/* A static-link build (FMI2_FUNCTION_PREFIX defined) prefixes the wrapper's external helpers
 * as manta_tick_config.h prefixes casadi's; a shared library hides them instead. */
#ifdef MANTA_SYMBOL_PREFIX
#define manta_model_info MANTA_PREFIXED(manta_model_info)
#define manta_log MANTA_PREFIXED(manta_log)
#define manta_alloc MANTA_PREFIXED(manta_alloc)
#define manta_free MANTA_PREFIXED(manta_free)
#define manta_allowed MANTA_PREFIXED(manta_allowed)
#define manta_initialize MANTA_PREFIXED(manta_initialize)
#define manta_do_ticks MANTA_PREFIXED(manta_do_ticks)
#define manta_defaults MANTA_PREFIXED(manta_defaults)
#define manta_real_range MANTA_PREFIXED(manta_real_range)
#define manta_uri_to_path MANTA_PREFIXED(manta_uri_to_path)
/* the version-independent core under the FMI 2.0 and 3.0 wrappers (manta_api.h) */
#define manta_api_info MANTA_PREFIXED(manta_api_info)
#define manta_fmi3_info MANTA_PREFIXED(manta_fmi3_info)
#define manta_log_cb MANTA_PREFIXED(manta_log_cb)
#define manta_instantiate MANTA_PREFIXED(manta_instantiate)
#define manta_free_instance MANTA_PREFIXED(manta_free_instance)
#define manta_setup_experiment MANTA_PREFIXED(manta_setup_experiment)
#define manta_enter_initialization MANTA_PREFIXED(manta_enter_initialization)
#define manta_exit_initialization MANTA_PREFIXED(manta_exit_initialization)
#define manta_terminate MANTA_PREFIXED(manta_terminate)
#define manta_reset MANTA_PREFIXED(manta_reset)
#define manta_do_step MANTA_PREFIXED(manta_do_step)
#define manta_time MANTA_PREFIXED(manta_time)
#define manta_get_real MANTA_PREFIXED(manta_get_real)
#define manta_check_real MANTA_PREFIXED(manta_check_real)
#define manta_put_real MANTA_PREFIXED(manta_put_real)
#define manta_values_changed MANTA_PREFIXED(manta_values_changed)
#define manta_check_fixed MANTA_PREFIXED(manta_check_fixed)
#define manta_unknown_vr MANTA_PREFIXED(manta_unknown_vr)
#define manta_ensure_initial MANTA_PREFIXED(manta_ensure_initial)
#define manta_get_state MANTA_PREFIXED(manta_get_state)
#define manta_set_state MANTA_PREFIXED(manta_set_state)
#define manta_free_state MANTA_PREFIXED(manta_free_state)
#define manta_serialized_size MANTA_PREFIXED(manta_serialized_size)
#define manta_serialize MANTA_PREFIXED(manta_serialize)
#define manta_deserialize MANTA_PREFIXED(manta_deserialize)
#define manta_directional MANTA_PREFIXED(manta_directional)
#define manta_adjoint MANTA_PREFIXED(manta_adjoint)
#define manta_sigma_chain MANTA_PREFIXED(manta_sigma_chain)
/* model exchange (manta_me.c) */
#define manta_me_info MANTA_PREFIXED(manta_me_info)
#define manta_fill_noise MANTA_PREFIXED(manta_fill_noise)
#define manta_fill_noise_due MANTA_PREFIXED(manta_fill_noise_due)
#define manta_bind_args MANTA_PREFIXED(manta_bind_args)
#define manta_me_start MANTA_PREFIXED(manta_me_start)
#define manta_me_set_time MANTA_PREFIXED(manta_me_set_time)
#define manta_me_set_states MANTA_PREFIXED(manta_me_set_states)
#define manta_me_get_states MANTA_PREFIXED(manta_me_get_states)
#define manta_me_derivatives MANTA_PREFIXED(manta_me_derivatives)
#define manta_me_nominals MANTA_PREFIXED(manta_me_nominals)
#define manta_me_enter_event_mode MANTA_PREFIXED(manta_me_enter_event_mode)
#define manta_me_enter_continuous MANTA_PREFIXED(manta_me_enter_continuous)
#define manta_me_update MANTA_PREFIXED(manta_me_update)
#define manta_me_completed_step MANTA_PREFIXED(manta_me_completed_step)
#define manta_me_output MANTA_PREFIXED(manta_me_output)
#define manta_me_der_index MANTA_PREFIXED(manta_me_der_index)
#define manta_me_get_der MANTA_PREFIXED(manta_me_get_der)
#define manta_me_directional MANTA_PREFIXED(manta_me_directional)
#define manta_me_values_changed MANTA_PREFIXED(manta_me_values_changed)
#define manta_me_state_index MANTA_PREFIXED(manta_me_state_index)
#endif

#if defined(__GNUC__) && !defined(_WIN32)
#pragma GCC visibility push(hidden)
#endif

/* Real value references are laid out in contiguous ranges, in this order. */
typedef enum {
    MANTA_INPUT = 0,   /* causality input: the set (not yet latched) inputs u */
    MANTA_OUTPUT,      /* causality output: the published (held) outputs y */
    MANTA_PARAM,       /* tunable parameter: the promoted parameters p */
    MANTA_START,       /* fixed parameter: the initial state x_start */
    MANTA_STATE,       /* local: the state x */
    MANTA_SIGMA,       /* tunable parameter: each noise component's sigma (the next draw's) */
    MANTA_N_RANGES
} manta_range;

/* Adjacent components refreshed at one rate (Hz; 0 = every tick): the schedule asks `due`
 * once per run and tick. */
typedef struct {
    int start, size;
    double rate;
} manta_run;

typedef struct {
    const char *model_identifier;
    const char *guid;
    double dt;
    int nx, nu, ny, nw, np;
    fmi2ValueReference first[MANTA_N_RANGES]; /* first Real vr of each range */
    fmi2ValueReference n_real;                /* Real vrs are 0 .. n_real - 1 */
    fmi2ValueReference vr_seed;               /* Integer noise_seed */
    fmi2ValueReference vr_noise_enabled;      /* Boolean noise_enabled */
    const double *x_start, *u_start, *p_start, *sigma; /* defaults (sigma: of each noise
                                                          * component, the start of m->sigma) */
    int n_u_runs, n_y_runs;
    const manta_run *u_runs, *y_runs;         /* the inputs and outputs by rate, in order */
    int n_so3;
    const int *so3_offsets;                   /* SO3 state slots (4 numbers), renormalised */
    const char *const *real_names;            /* names of Real vrs, for messages */
    int seed_start;
    int noise_enabled_start;
    int n_w_runs;
    const manta_run *w_runs;                  /* the noise channels by the rate of the ticks
                                               * that read them (0: every tick): doStep draws
                                               * a rated one only where due */
} manta_model;

extern const manta_model manta_model_info;

typedef int (*manta_eval_fn)(const casadi_real **arg, casadi_real **res, casadi_int *iw,
                             casadi_real *w, int mem);
typedef int (*manta_work_fn)(casadi_int *, casadi_int *, casadi_int *, casadi_int *);

/* Model exchange (fmu/model_exchange.py renders it into manta_model.c; manta_me.c uses it).
 * `dynamics` is NULL when the FMU offers co-simulation only. */
typedef struct {
    int nxc;                        /* number of continuous states */
    const int *xc;                  /* the state component of each continuous state */
    fmi2ValueReference first_der;   /* der(...) Reals: first_der .. first_der + nxc - 1 */
    const int *is_continuous;       /* per state component: 1 continuous, 0 discrete */
    const int *der_sizes;           /* FMI 3.0: size of the der array starting at k, else 0 */
    manta_eval_fn dynamics;         /* (t, x, u, w, p) -> (xdot, x_discrete, y) */
    manta_eval_fn dynamics_fwd;     /* its forward mode */
    manta_work_fn dynamics_work, dynamics_fwd_work;
    manta_eval_fn xdot;             /* (t, x, u, w, p) -> xdot only: the solver's right side */
    manta_work_fn xdot_work;
} manta_me_model;

extern const manta_me_model manta_me_info;

typedef enum {
    MANTA_INSTANTIATED = 0,
    MANTA_INIT_MODE,
    MANTA_STEP_COMPLETE,
    MANTA_TERMINATED,
    MANTA_EVENT_MODE,       /* model exchange */
    MANTA_CONTINUOUS_MODE,  /* model exchange: continuous-time mode */
    MANTA_ERROR
} manta_phase;

#define MANTA_KIND_CS 0
#define MANTA_KIND_ME 1

/* What get/set/serialize FMU state copies: scalars here, vectors in `vals`. */
typedef struct {
    int32_t phase;
    int32_t seed;
    int32_t noise_enabled;
    int32_t initialized;    /* x, u_latched, y hold the initial values at t0 */
    double t0;
    uint64_t n;             /* ticks since t0 (ME: the tick of the last time event) */
    /* model exchange (after the co-simulation fields, whose byte layout stays) */
    double t_me;            /* the time set by the importer */
    uint64_t n_next;        /* the tick of the next time event */
    int32_t event_wanted;   /* a value was changed: an event at the next tick boundary */
    int32_t kind;           /* MANTA_KIND_CS or MANTA_KIND_ME */
} manta_scalars;

typedef struct {
    fmi2CallbackFunctions cb;
    char *name;
    char *resource_dir;     /* decoded file path of fmuResourceLocation, or NULL */
    int logging;
    manta_scalars s;
    /* vals = [x | x_start | u | u_latched | y | p | xd_next | sigma], one allocation */
    double *vals;
    size_t n_vals;
    double *x, *x_start, *u, *u_latched, *y, *p;
    double *sigma;          /* the noise sigmas the draws scale by (tunable, start md->sigma) */
    double *xd_next;        /* ME: discrete state update of the current tick, due at t_n+1 */
    /* ME scratch: xdot, x_discrete, y at (t, x), valid while me_valid; seeds of derivatives */
    double *me_xdot, *me_xdisc, *me_y, *me_seed, *me_sens;
    double *me_xout;        /* x with the discrete components of xd_next: what y reads */
    int me_valid;           /* 1: me_xdot is current, 2: all three are */
    int me_changed;         /* a set call changed a value (reset by manta_values_changed) */
    /* scratch for one tick */
    double *x_next, *y_fresh, *noise, *t_buf;
    const casadi_real **arg;
    casadi_real **res;
    casadi_int *iw;
    casadi_real *work;
} manta_instance;

/* manta_core.c */
void manta_log(manta_instance *m, fmi2Status status, const char *category, const char *fmt, ...);
void *manta_alloc(const fmi2CallbackFunctions *cb, size_t n, size_t size);
void manta_free(const fmi2CallbackFunctions *cb, void *p);
int manta_allowed(manta_instance *m, const char *fn, unsigned phases);
int manta_initialize(manta_instance *m);
fmi2Status manta_do_ticks(manta_instance *m, uint64_t k);
void manta_defaults(manta_instance *m);
int manta_real_range(fmi2ValueReference vr, int *index);
char *manta_uri_to_path(const fmi2CallbackFunctions *cb, const char *uri);
void manta_fill_noise(manta_instance *m, uint64_t block, double *out);
/* doStep's noise block into m->noise: the channels due at `block` (manta_core.c) */
void manta_fill_noise_due(manta_instance *m, uint64_t block);
void manta_bind_args(manta_instance *m, double t, const double *noise);

#define MANTA_PHASE(p) (1u << (p))
#define MANTA_ANY_LIVE (MANTA_PHASE(MANTA_INSTANTIATED) | MANTA_PHASE(MANTA_INIT_MODE) | \
                        MANTA_PHASE(MANTA_STEP_COMPLETE) | MANTA_PHASE(MANTA_TERMINATED) | \
                        MANTA_PHASE(MANTA_EVENT_MODE) | MANTA_PHASE(MANTA_CONTINUOUS_MODE) | \
                        MANTA_PHASE(MANTA_ERROR))
/* Between steps (co-simulation) or between integrator steps and events (model exchange):
 * where inputs and tunable parameters may be set. */
#define MANTA_RUNNING (MANTA_PHASE(MANTA_STEP_COMPLETE) | MANTA_PHASE(MANTA_EVENT_MODE) | \
                       MANTA_PHASE(MANTA_CONTINUOUS_MODE))

#if defined(__GNUC__) && !defined(_WIN32)
#pragma GCC visibility pop
#endif

#endif /* MANTA_FMU_H */
