/* manta FMU: the version-independent core under the FMI 2.0 and FMI 3.0 wrappers.
 *
 * manta_fmi2.c and manta_fmi3.c are thin adapters: they translate their standard's arguments
 * and types, then call these functions, which hold every check, message and computation once.
 * Value references passed here are always *component* Real references (the FMI 2.0 numbering:
 * one per scalar); the FMI 3.0 wrapper expands its array references into them.
 * Statuses are fmi2Status values; fmi3Status has the same numbers for OK .. Fatal.
 * Every function here is hidden (not exported from the FMU's library).
 */
#ifndef MANTA_API_H
#define MANTA_API_H

#include "manta_fmu.h"

#if defined(__GNUC__) && !defined(_WIN32)
#pragma GCC visibility push(hidden)
#endif

/* The names a message needs, defined once by the wrapper linked into the binary. */
typedef struct {
    const char *sequence;    /* the calling sequence of the standard, for refused calls */
    const char *leave_error; /* how to leave the error state */
    const char *exit_init;   /* the exit-initialisation function */
    const char *reset;       /* the reset function */
    const char *state_size;  /* the serialised-size function */
} manta_api;

extern const manta_api manta_api_info;

/* The FMI 3.0 array table, generated into manta_model.c of an FMI 3.0 FMU only: sizes[vr] is
 * the number of components of the array whose first component Real reference is vr, 0 for
 * the other components (an FMI 3.0 Float64 shares its reference with its first component). */
typedef struct {
    const int *sizes;
    fmi2ValueReference vr_time; /* the independent variable `time` */
} manta_fmi3_model;

extern const manta_fmi3_model manta_fmi3_info;

/* manta_instance.c: lifecycle and stepping */
void manta_log_cb(const fmi2CallbackFunctions *cb, const char *name, const char *fmt, ...);
manta_instance *manta_instantiate(const char *fn, const char *name, const char *guid,
                                  const char *resources, const fmi2CallbackFunctions *cb,
                                  int logging);
void manta_free_instance(manta_instance *m);
fmi2Status manta_setup_experiment(manta_instance *m, const char *fn, double start_time);
fmi2Status manta_enter_initialization(manta_instance *m, const char *fn);
fmi2Status manta_exit_initialization(manta_instance *m, const char *fn);
fmi2Status manta_terminate(manta_instance *m, const char *fn);
fmi2Status manta_reset(manta_instance *m, const char *fn);
fmi2Status manta_do_step(manta_instance *m, const char *fn, double t, double h);
double manta_time(const manta_instance *m);

/* manta_values.c: one component at a time; setters check everything before writing */
fmi2Status manta_get_real(manta_instance *m, const char *fn, fmi2ValueReference vr,
                          double *value);
int manta_check_real(manta_instance *m, const char *fn, fmi2ValueReference vr, double value);
void manta_put_real(manta_instance *m, fmi2ValueReference vr, double value);
void manta_values_changed(manta_instance *m);
int manta_check_fixed(manta_instance *m, const char *fn, fmi2ValueReference vr,
                      fmi2ValueReference expected, const char *type, const char *name);
int manta_unknown_vr(manta_instance *m, const char *fn, fmi2ValueReference vr, const char *type);
int manta_ensure_initial(manta_instance *m);

/* manta_state.c: FMU state snapshots and their bytes */
fmi2Status manta_get_state(manta_instance *m, const char *fn, void **state);
fmi2Status manta_set_state(manta_instance *m, const char *fn, const void *state);
fmi2Status manta_free_state(manta_instance *m, void **state);
size_t manta_serialized_size(const manta_instance *m);
fmi2Status manta_serialize(manta_instance *m, const char *fn, const void *state,
                           unsigned char *bytes, size_t size);
fmi2Status manta_deserialize(manta_instance *m, const char *fn, const unsigned char *bytes,
                             size_t size, void **state);

/* manta_derivatives.c: exact partial derivatives from casadi's forward and reverse modes */
fmi2Status manta_directional(manta_instance *m, const char *fn,
                             const fmi2ValueReference unknowns[], size_t n_unknowns,
                             const fmi2ValueReference knowns[], size_t n_knowns,
                             const double seed[], double sensitivity[]);
fmi2Status manta_adjoint(manta_instance *m, const char *fn,
                         const fmi2ValueReference unknowns[], size_t n_unknowns,
                         const fmi2ValueReference knowns[], size_t n_knowns,
                         const double seed[], double sensitivity[]);
/* dw_j <- dw_j z_j, z the standard normals of noise block `block`: seeds on the sigmas as
 * seeds on the noise w = sigma z (0 with the noise off) */
void manta_sigma_chain(const manta_instance *m, uint64_t block, double *dw);

/* manta_me.c: model exchange over the same instance (kind MANTA_KIND_ME).
 * Event information, the same in both versions. */
typedef struct {
    int new_discrete_states_needed;
    int terminate;
    int nominals_changed;
    int values_changed;
    int next_time_defined;
    double next_time;
} manta_event_info;

fmi2Status manta_me_start(manta_instance *m, const char *fn);
fmi2Status manta_me_set_time(manta_instance *m, const char *fn, double t);
fmi2Status manta_me_set_states(manta_instance *m, const char *fn, const double x[], size_t n);
fmi2Status manta_me_get_states(manta_instance *m, const char *fn, double x[], size_t n);
fmi2Status manta_me_derivatives(manta_instance *m, const char *fn, double dx[], size_t n);
fmi2Status manta_me_nominals(manta_instance *m, const char *fn, double v[], size_t n);
fmi2Status manta_me_enter_event_mode(manta_instance *m, const char *fn);
fmi2Status manta_me_enter_continuous(manta_instance *m, const char *fn);
fmi2Status manta_me_update(manta_instance *m, const char *fn, manta_event_info *info);
fmi2Status manta_me_completed_step(manta_instance *m, const char *fn, int *enter_event,
                                   int *terminate);
fmi2Status manta_me_output(manta_instance *m, const char *fn, int index, double *value);
int manta_me_der_index(const manta_instance *m, fmi2ValueReference vr);
fmi2Status manta_me_get_der(manta_instance *m, const char *fn, fmi2ValueReference vr,
                            double *value);
fmi2Status manta_me_directional(manta_instance *m, const char *fn,
                                const fmi2ValueReference unknowns[], size_t n_unknowns,
                                const fmi2ValueReference knowns[], size_t n_knowns,
                                const double seed[], double sensitivity[]);
void manta_me_values_changed(manta_instance *m, int restored);

#if defined(__GNUC__) && !defined(_WIN32)
#pragma GCC visibility pop
#endif

#endif /* MANTA_API_H */
