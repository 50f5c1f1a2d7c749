/* manta FMU: fmi2Get/Set Real, Integer, Boolean, String.
 *
 * Setters check every value reference and value first and write nothing if one is refused:
 * unknown references, non-finite values, outputs and locals, and fixed parameters after
 * initialisation are rejected with fmi2Error and a log message naming the variable. */
#include <math.h>
#include <string.h>

#include "manta_fmu.h"

#define P(x) MANTA_PHASE(MANTA_##x)
#define M(c) ((manta_instance *)(c))
#define BEFORE_INIT (P(INSTANTIATED) | P(INIT_MODE))

static double *range_values(manta_instance *m, int range) {
    switch (range) {
    case MANTA_INPUT: return m->u;
    case MANTA_OUTPUT: return m->y;
    case MANTA_PARAM: return m->p;
    case MANTA_START: return m->x_start;
    default: return m->x;
    }
}

static int unknown_vr(manta_instance *m, const char *fn, fmi2ValueReference vr, const char *type) {
    manta_log(m, fmi2Error, "logStatusError",
              "%s: unknown value reference %u; this FMU has no %s variable with it (see "
              "modelDescription.xml).", fn, (unsigned)vr, type);
    return 0;
}

/* Before exit from initialisation, outputs and states are computed from the current values. */
static int ensure_initial(manta_instance *m) {
    if (m->s.initialized) return 1;
    if (m->s.phase != MANTA_INSTANTIATED && m->s.phase != MANTA_INIT_MODE) return 1;
    return manta_initialize(m);
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    manta_instance *m = M(c);
    size_t i;
    int index, range;
    if (!manta_allowed(m, "fmi2GetReal", MANTA_ANY_LIVE)) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error;
    for (i = 0; i < nvr; ++i) {
        range = manta_real_range(vr[i], &index);
        if (range < 0) return unknown_vr(m, "fmi2GetReal", vr[i], "Real"), fmi2Error;
        if ((range == MANTA_OUTPUT || range == MANTA_STATE) && !ensure_initial(m)) return fmi2Error;
        value[i] = range_values(m, range)[index];
    }
    return fmi2OK;
}

static int settable(manta_instance *m, fmi2ValueReference vr, int range) {
    const char *name = manta_model_info.real_names[vr];
    unsigned phase = MANTA_PHASE(m->s.phase);
    if (range == MANTA_OUTPUT || range == MANTA_STATE) {
        manta_log(m, fmi2Error, "logStatusError",
                  "fmi2SetReal: %s is %s and cannot be set; set its start parameter or the "
                  "inputs instead.", name, range == MANTA_OUTPUT ? "an output" : "a state (local)");
        return 0;
    }
    if (range == MANTA_START && !(phase & BEFORE_INIT)) {
        manta_log(m, fmi2Error, "logStatusError",
                  "fmi2SetReal: %s is a fixed parameter (an initial state); set it before "
                  "fmi2ExitInitializationMode, or use fmi2Reset first.", name);
        return 0;
    }
    if (!(phase & (BEFORE_INIT | P(STEP_COMPLETE)))) {
        manta_log(m, fmi2Error, "logStatusError",
                  "fmi2SetReal: %s cannot be set in this state (only before or between steps).",
                  name);
        return 0;
    }
    return 1;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    manta_instance *m = M(c);
    size_t i;
    int index, range;
    if (!manta_allowed(m, "fmi2SetReal", MANTA_ANY_LIVE)) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error;
    for (i = 0; i < nvr; ++i) {
        range = manta_real_range(vr[i], &index);
        if (range < 0) return unknown_vr(m, "fmi2SetReal", vr[i], "Real"), fmi2Error;
        if (!settable(m, vr[i], range)) return fmi2Error;
        if (!isfinite(value[i])) {
            manta_log(m, fmi2Error, "logStatusError",
                      "fmi2SetReal: %s = %g refused; values must be finite (no NaN or inf). "
                      "The previous value %g is kept.", manta_model_info.real_names[vr[i]],
                      value[i], range_values(m, range)[index]);
            return fmi2Error;
        }
    }
    for (i = 0; i < nvr; ++i) {
        range = manta_real_range(vr[i], &index);
        range_values(m, range)[index] = value[i];
    }
    if (m->s.phase != MANTA_STEP_COMPLETE) m->s.initialized = 0;
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    manta_instance *m = M(c);
    size_t i;
    if (!manta_allowed(m, "fmi2GetInteger", MANTA_ANY_LIVE)) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error;
    for (i = 0; i < nvr; ++i) {
        if (vr[i] != manta_model_info.vr_seed) {
            return unknown_vr(m, "fmi2GetInteger", vr[i], "Integer"), fmi2Error;
        }
        value[i] = m->s.seed;
    }
    return fmi2OK;
}

static int fixed_settable(manta_instance *m, const char *fn, const char *name) {
    if (MANTA_PHASE(m->s.phase) & BEFORE_INIT) return 1;
    manta_log(m, fmi2Error, "logStatusError",
              "%s: %s is a fixed parameter; set it before fmi2ExitInitializationMode (or call "
              "fmi2Reset first).", fn, name);
    return 0;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    manta_instance *m = M(c);
    size_t i;
    if (!manta_allowed(m, "fmi2SetInteger", MANTA_ANY_LIVE)) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error;
    for (i = 0; i < nvr; ++i) {
        if (vr[i] != manta_model_info.vr_seed) {
            return unknown_vr(m, "fmi2SetInteger", vr[i], "Integer"), fmi2Error;
        }
        if (!fixed_settable(m, "fmi2SetInteger", "noise_seed")) return fmi2Error;
    }
    for (i = 0; i < nvr; ++i) m->s.seed = value[i];
    if (nvr) m->s.initialized = 0;
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    manta_instance *m = M(c);
    size_t i;
    if (!manta_allowed(m, "fmi2GetBoolean", MANTA_ANY_LIVE)) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error;
    for (i = 0; i < nvr; ++i) {
        if (vr[i] != manta_model_info.vr_noise_enabled) {
            return unknown_vr(m, "fmi2GetBoolean", vr[i], "Boolean"), fmi2Error;
        }
        value[i] = m->s.noise_enabled ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    manta_instance *m = M(c);
    size_t i;
    if (!manta_allowed(m, "fmi2SetBoolean", MANTA_ANY_LIVE)) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error;
    for (i = 0; i < nvr; ++i) {
        if (vr[i] != manta_model_info.vr_noise_enabled) {
            return unknown_vr(m, "fmi2SetBoolean", vr[i], "Boolean"), fmi2Error;
        }
        if (!fixed_settable(m, "fmi2SetBoolean", "noise_enabled")) return fmi2Error;
    }
    for (i = 0; i < nvr; ++i) m->s.noise_enabled = value[i] ? 1 : 0;
    if (nvr) m->s.initialized = 0;
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    manta_instance *m = M(c);
    (void)value;
    if (!manta_allowed(m, "fmi2GetString", MANTA_ANY_LIVE)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    return unknown_vr(m, "fmi2GetString", vr ? vr[0] : 0, "String"), fmi2Error;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    manta_instance *m = M(c);
    (void)value;
    if (!manta_allowed(m, "fmi2SetString", MANTA_ANY_LIVE)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    return unknown_vr(m, "fmi2SetString", vr ? vr[0] : 0, "String"), fmi2Error;
}
