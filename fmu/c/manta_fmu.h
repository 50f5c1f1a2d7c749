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
    const double *x_start, *u_start, *p_start, *sigma; /* defaults and per-tick noise sigma */
    int n_u_runs, n_y_runs;
    const manta_run *u_runs, *y_runs;         /* the inputs and outputs by rate, in order */
    int n_so3;
    const int *so3_offsets;                   /* SO3 state slots (4 numbers), renormalised */
    const char *const *real_names;            /* names of Real vrs, for messages */
    int seed_start;
    int noise_enabled_start;
} manta_model;

extern const manta_model manta_model_info;

typedef enum {
    MANTA_INSTANTIATED = 0,
    MANTA_INIT_MODE,
    MANTA_STEP_COMPLETE,
    MANTA_TERMINATED,
    MANTA_ERROR
} manta_phase;

/* What get/set/serialize FMU state copies: scalars here, vectors in `vals`. */
typedef struct {
    int32_t phase;
    int32_t seed;
    int32_t noise_enabled;
    int32_t initialized;    /* x, u_latched, y hold the initial values at t0 */
    double t0;
    uint64_t n;             /* ticks since t0 */
} manta_scalars;

typedef struct {
    fmi2CallbackFunctions cb;
    char *name;
    char *resource_dir;     /* decoded file path of fmuResourceLocation, or NULL */
    int logging;
    manta_scalars s;
    /* vals = [x | x_start | u | u_latched | y | p], one allocation */
    double *vals;
    size_t n_vals;
    double *x, *x_start, *u, *u_latched, *y, *p;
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

#define MANTA_PHASE(p) (1u << (p))
#define MANTA_ANY_LIVE (MANTA_PHASE(MANTA_INSTANTIATED) | MANTA_PHASE(MANTA_INIT_MODE) | \
                        MANTA_PHASE(MANTA_STEP_COMPLETE) | MANTA_PHASE(MANTA_TERMINATED) | \
                        MANTA_PHASE(MANTA_ERROR))

#if defined(__GNUC__) && !defined(_WIN32)
#pragma GCC visibility pop
#endif

#endif /* MANTA_FMU_H */
