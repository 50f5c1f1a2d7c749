/* manta FMU: reading and writing variables, one Real component at a time (both FMI versions).
 *
 * The wrappers check every value reference and value first and write nothing if one is
 * refused: unknown references, non-finite values, outputs and locals, and fixed parameters
 * after initialisation are rejected with fmi2Error and a log message naming the variable. */
#include <math.h>
#include <string.h>

#include "manta_api.h"

#if defined(__GNUC__) && !defined(_WIN32)
#pragma GCC visibility push(hidden)
#endif

#define P(x) MANTA_PHASE(MANTA_##x)
#define BEFORE_INIT (P(INSTANTIATED) | P(INIT_MODE))

static double *range_values(manta_instance *m, int range) {
    switch (range) {
    case MANTA_INPUT: return m->u;
    case MANTA_OUTPUT: return m->y;
    case MANTA_PARAM: return m->p;
    case MANTA_START: return m->x_start;
    case MANTA_SIGMA: return m->sigma;
    default: return m->x;
    }
}

int manta_unknown_vr(manta_instance *m, const char *fn, fmi2ValueReference vr, const char *type) {
    manta_log(m, fmi2Error, "logStatusError",
              "%s: unknown value reference %u; this FMU has no %s variable with it (see "
              "modelDescription.xml).", fn, (unsigned)vr, type);
    return 0;
}

/* Before exit from initialisation, outputs and states are computed from the current values. */
int manta_ensure_initial(manta_instance *m) {
    if (m->s.initialized) return 1;
    if (m->s.phase != MANTA_INSTANTIATED && m->s.phase != MANTA_INIT_MODE) return 1;
    return manta_initialize(m);
}

fmi2Status manta_get_real(manta_instance *m, const char *fn, fmi2ValueReference vr,
                          double *value) {
    int index, range = manta_real_range(vr, &index);
    if (range < 0) {
        if (manta_me_der_index(m, vr) >= 0) return manta_me_get_der(m, fn, vr, value);
        return manta_unknown_vr(m, fn, vr, "Real"), fmi2Error;
    }
    if ((range == MANTA_OUTPUT || range == MANTA_STATE) && !manta_ensure_initial(m))
        return fmi2Error;
    if (range == MANTA_OUTPUT && m->s.kind == MANTA_KIND_ME)
        return manta_me_output(m, fn, index, value);
    *value = range_values(m, range)[index];
    return fmi2OK;
}

static int settable(manta_instance *m, const char *fn, fmi2ValueReference vr, int range) {
    const char *name = manta_model_info.real_names[vr];
    unsigned phase = MANTA_PHASE(m->s.phase);
    if (range == MANTA_OUTPUT || range == MANTA_STATE) {
        manta_log(m, fmi2Error, "logStatusError",
                  "%s: %s is %s and cannot be set; set its start parameter or the "
                  "inputs instead.", fn, name,
                  range == MANTA_OUTPUT ? "an output" : "a state (local)");
        return 0;
    }
    if (range == MANTA_START && !(phase & BEFORE_INIT)) {
        manta_log(m, fmi2Error, "logStatusError",
                  "%s: %s is a fixed parameter (an initial state); set it before "
                  "%s, or use %s first.", fn, name, manta_api_info.exit_init,
                  manta_api_info.reset);
        return 0;
    }
    if (!(phase & (BEFORE_INIT | MANTA_RUNNING))) {
        manta_log(m, fmi2Error, "logStatusError",
                  "%s: %s cannot be set in this state (only before or between steps).", fn,
                  name);
        return 0;
    }
    return 1;
}

/* 1 if `value` may be written to the Real `vr` now; else logs why and returns 0. */
int manta_check_real(manta_instance *m, const char *fn, fmi2ValueReference vr, double value) {
    int index, range = manta_real_range(vr, &index);
    if (range < 0 && manta_me_der_index(m, vr) >= 0) {
        manta_log(m, fmi2Error, "logStatusError", "%s: a state derivative (value reference "
                  "%u) is computed and cannot be set.", fn, (unsigned)vr);
        return 0;
    }
    if (range < 0) return manta_unknown_vr(m, fn, vr, "Real");
    if (!settable(m, fn, vr, range)) return 0;
    if (!isfinite(value)) {
        manta_log(m, fmi2Error, "logStatusError",
                  "%s: %s = %g refused; values must be finite (no NaN or inf). "
                  "The previous value %g is kept.", fn, manta_model_info.real_names[vr],
                  value, range_values(m, range)[index]);
        return 0;
    }
    if (range == MANTA_SIGMA && !(value >= 0.0)) {
        manta_log(m, fmi2Error, "logStatusError",
                  "%s: %s = %g refused; a noise sigma is a standard deviation, >= 0 (0 turns "
                  "the channel off). The previous value %g is kept.", fn,
                  manta_model_info.real_names[vr], value, range_values(m, range)[index]);
        return 0;
    }
    return 1;
}

/* Writes a value manta_check_real accepted. */
void manta_put_real(manta_instance *m, fmi2ValueReference vr, double value) {
    int index, range = manta_real_range(vr, &index);
    if (range >= 0) {
        if (range_values(m, range)[index] != value) m->me_changed = 1;
        range_values(m, range)[index] = value;
    }
}

/* After a batch of writes: initial outputs are recomputed from the new values on demand. */
void manta_values_changed(manta_instance *m) {
    if (!(MANTA_PHASE(m->s.phase) & MANTA_RUNNING)) m->s.initialized = 0;
    manta_me_values_changed(m, 0);
}

/* 1 if the fixed (non-Real) parameter `expected` named `name` may be set through `vr` now. */
int manta_check_fixed(manta_instance *m, const char *fn, fmi2ValueReference vr,
                      fmi2ValueReference expected, const char *type, const char *name) {
    if (vr != expected) return manta_unknown_vr(m, fn, vr, type);
    if (MANTA_PHASE(m->s.phase) & BEFORE_INIT) return 1;
    manta_log(m, fmi2Error, "logStatusError",
              "%s: %s is a fixed parameter; set it before %s (or call %s first).", fn, name,
              manta_api_info.exit_init, manta_api_info.reset);
    return 0;
}

#if defined(__GNUC__) && !defined(_WIN32)
#pragma GCC visibility pop
#endif
