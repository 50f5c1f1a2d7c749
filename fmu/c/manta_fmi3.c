/* manta FMU: the FMI 3.0 Co-Simulation and Model Exchange functions, a thin adapter over the
 * shared core
 * (manta_api.h), the same core as the FMI 2.0 wrapper (manta_fmi2.c).
 *
 * What this file adds to the core: FMI 3.0 arrays (a Float64 of n components is n consecutive
 * component references, manta_fmi3_info), the independent variable `time`, the FMI 3.0 logger
 * (bridged to the core's FMI 2.0-style callback), and refusals of everything this FMU does not
 * offer (model exchange, scheduled execution, event mode, clocks, configuration mode). */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "manta_api.h"

#define ALL MANTA_ANY_LIVE
#define M(c) ((manta_instance *)(c))
#define S(status) ((fmi3Status)(status))

const manta_api manta_api_info = {
    "FMI 3.0 co-simulation calling sequence: fmi3InstantiateCoSimulation, "
    "fmi3EnterInitializationMode, fmi3ExitInitializationMode, fmi3DoStep..., fmi3Terminate",
    "call fmi3Reset, fmi3SetFMUState or fmi3FreeInstance",
    "fmi3ExitInitializationMode",
    "fmi3Reset",
    "fmi3SerializedFMUStateSize",
};

/* The importer's FMI 3.0 logger, reached through the core's FMI 2.0-style callback. */
typedef struct {
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log;
} fmi3_host;

static void bridge_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                          fmi2String category, fmi2String message, ...) {
    const fmi3_host *host = (const fmi3_host *)env;
    char buf[1200];
    va_list ap;
    (void)name;
    if (host == NULL || host->log == NULL || message == NULL) return;
    va_start(ap, message);
    vsnprintf(buf, sizeof buf, message, ap);
    va_end(ap);
    host->log(host->environment, S(status), category, buf);
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    (void)nCategories;
    (void)categories;
    if (instance == NULL) return fmi3Error;
    M(instance)->logging = loggingOn ? 1 : 0;
    return fmi3OK;
}

static void log_host(fmi3InstanceEnvironment env, fmi3LogMessageCallback log, const char *msg) {
    if (log != NULL) log(env, fmi3Error, "logStatusError", msg);
}

/* The host record the core's logger reaches the FMI 3.0 logger through; NULL (logged). */
static fmi3_host *new_host(fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                           const char *fn) {
    fmi3_host *host = (fmi3_host *)calloc(1, sizeof *host);
    if (host == NULL) {
        char msg[128];
        snprintf(msg, sizeof msg, "%s: out of memory.", fn);
        log_host(env, log, msg);
        return NULL;
    }
    host->environment = env;
    host->log = log;
    return host;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    static const char fn[] = "fmi3InstantiateModelExchange";
    fmi3_host *host;
    manta_instance *m;
    (void)visible;
    if (manta_me_info.dynamics == NULL) {
        log_host(instanceEnvironment, logMessage, "fmi3InstantiateModelExchange: this FMU was "
                 "exported for co-simulation only; instantiate it with "
                 "fmi3InstantiateCoSimulation, or export it with kinds=('cs', 'me').");
        return NULL;
    }
    host = new_host(instanceEnvironment, logMessage, fn);
    if (host == NULL) return NULL;
    {
        fmi2CallbackFunctions cb = {bridge_logger, NULL, NULL, NULL, host};
        m = manta_instantiate(fn, instanceName, instantiationToken, resourcePath, &cb,
                              loggingOn);
    }
    if (m == NULL) {
        free(host);
        return NULL;
    }
    m->s.kind = MANTA_KIND_ME;
    return m;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible;
    (void)loggingOn, (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    log_host(instanceEnvironment, logMessage, "fmi3InstantiateScheduledExecution: this FMU "
             "supports only co-simulation; instantiate it with fmi3InstantiateCoSimulation.");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    fmi3_host *host;
    manta_instance *m;
    (void)visible, (void)earlyReturnAllowed, (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    host = new_host(instanceEnvironment, logMessage, "fmi3InstantiateCoSimulation");
    if (host == NULL) return NULL;
    {
        fmi2CallbackFunctions cb = {bridge_logger, NULL, NULL, NULL, host};
        if (eventModeUsed) {
            manta_log_cb(&cb, instanceName, "fmi3InstantiateCoSimulation: eventModeUsed = true, "
                         "but this FMU has no event mode (hasEventMode = false); instantiate "
                         "it with eventModeUsed = false.");
            free(host);
            return NULL;
        }
        if (nRequiredIntermediateVariables > 0) {
            manta_log_cb(&cb, instanceName, "fmi3InstantiateCoSimulation: %lu intermediate "
                         "variables requested; this FMU provides none (it never returns "
                         "early).", (unsigned long)nRequiredIntermediateVariables);
            free(host);
            return NULL;
        }
        m = manta_instantiate("fmi3InstantiateCoSimulation", instanceName, instantiationToken,
                              resourcePath, &cb, loggingOn);
    }
    if (m == NULL) free(host);
    return m;
}

void fmi3FreeInstance(fmi3Instance instance) {
    void *host;
    if (instance == NULL) return;
    host = M(instance)->cb.componentEnvironment;
    manta_free_instance(M(instance));
    free(host);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    static const char fn[] = "fmi3EnterInitializationMode";
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    if (manta_setup_experiment(M(instance), fn, startTime) != fmi2OK) return fmi3Error;
    return S(manta_enter_initialization(M(instance), fn));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    return S(manta_exit_initialization(M(instance), "fmi3ExitInitializationMode"));
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    return S(manta_terminate(M(instance), "fmi3Terminate"));
}

fmi3Status fmi3Reset(fmi3Instance instance) { return S(manta_reset(M(instance), "fmi3Reset")); }

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    fmi2Status status;
    (void)noSetFMUStatePriorToCurrentPoint;
    status = manta_do_step(M(instance), "fmi3DoStep", currentCommunicationPoint,
                           communicationStepSize);
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (lastSuccessfulTime && instance) *lastSuccessfulTime = manta_time(M(instance));
    return S(status);
}

/* ---- values: arrays over the core's component references ---- */

/* The number of values behind reference vr (1 for time), or 0 (logged) for an unknown one. */
static size_t n_values(manta_instance *m, const char *fn, fmi3ValueReference vr) {
    if (vr == manta_fmi3_info.vr_time) return 1;
    if (vr < manta_model_info.n_real && manta_fmi3_info.sizes[vr] > 0)
        return (size_t)manta_fmi3_info.sizes[vr];
    if (manta_me_der_index(m, vr) >= 0 && manta_me_info.der_sizes[vr - manta_me_info.first_der] > 0)
        return (size_t)manta_me_info.der_sizes[vr - manta_me_info.first_der];
    manta_unknown_vr(m, fn, vr, "Float64");
    return 0;
}

/* 1 if the references hold exactly nValues values; else logged, 0. */
static int count_matches(manta_instance *m, const char *fn, const fmi3ValueReference vr[],
                         size_t nvr, size_t nValues) {
    size_t i, total = 0, k;
    for (i = 0; i < nvr; ++i) {
        k = n_values(m, fn, vr[i]);
        if (k == 0) return 0;
        total += k;
    }
    if (total != nValues) {
        manta_log(m, fmi2Error, "logStatusError",
                  "%s: nValues = %lu, but the %lu value references hold %lu values (an array "
                  "counts all its elements).", fn, (unsigned long)nValues, (unsigned long)nvr,
                  (unsigned long)total);
        return 0;
    }
    return 1;
}

#define CHECK_ARRAYS(fn)                                                                       \
    if (!manta_allowed(M(instance), fn, ALL)) return fmi3Error;                               \
    if ((nvr > 0 && vr == NULL) || (nValues > 0 && values == NULL)) return fmi3Error

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
    static const char fn[] = "fmi3GetFloat64";
    manta_instance *m = M(instance);
    size_t i, c = 0, k, n;
    CHECK_ARRAYS(fn);
    if (!count_matches(m, fn, vr, nvr, nValues)) return fmi3Error;
    for (i = 0; i < nvr; ++i) {
        if (vr[i] == manta_fmi3_info.vr_time) {
            values[c++] = manta_time(m);
            continue;
        }
        n = n_values(m, fn, vr[i]);
        for (k = 0; k < n; ++k) {
            if (manta_get_real(m, fn, vr[i] + (fmi3ValueReference)k, &values[c++]) != fmi2OK)
                return fmi3Error;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    static const char fn[] = "fmi3SetFloat64";
    manta_instance *m = M(instance);
    size_t i, c = 0, k, n;
    CHECK_ARRAYS(fn);
    if (!count_matches(m, fn, vr, nvr, nValues)) return fmi3Error;
    for (i = 0; i < nvr; ++i) {
        if (vr[i] == manta_fmi3_info.vr_time) {
            manta_log(m, fmi2Error, "logStatusError", "%s: time is the independent variable "
                      "and cannot be set; it advances with fmi3DoStep.", fn);
            return fmi3Error;
        }
        n = n_values(m, fn, vr[i]);
        for (k = 0; k < n; ++k, ++c) {
            if (!manta_check_real(m, fn, vr[i] + (fmi3ValueReference)k, values[c]))
                return fmi3Error;
        }
    }
    for (i = 0, c = 0; i < nvr; ++i) {
        n = n_values(m, fn, vr[i]);
        for (k = 0; k < n; ++k) manta_put_real(m, vr[i] + (fmi3ValueReference)k, values[c++]);
    }
    manta_values_changed(m);
    return fmi3OK;
}

/* Scalars: nValues must equal nvr. */
static int scalars(manta_instance *m, const char *fn, size_t nvr, size_t nValues) {
    if (nvr == nValues) return 1;
    manta_log(m, fmi2Error, "logStatusError", "%s: nValues = %lu for %lu scalar value "
              "references.", fn, (unsigned long)nValues, (unsigned long)nvr);
    return 0;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Int32 values[], size_t nValues) {
    static const char fn[] = "fmi3GetInt32";
    size_t i;
    CHECK_ARRAYS(fn);
    if (!scalars(M(instance), fn, nvr, nValues)) return fmi3Error;
    for (i = 0; i < nvr; ++i) {
        if (vr[i] != manta_model_info.vr_seed)
            return manta_unknown_vr(M(instance), fn, vr[i], "Int32"), fmi3Error;
        values[i] = M(instance)->s.seed;
    }
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Int32 values[], size_t nValues) {
    static const char fn[] = "fmi3SetInt32";
    size_t i;
    CHECK_ARRAYS(fn);
    if (!scalars(M(instance), fn, nvr, nValues)) return fmi3Error;
    for (i = 0; i < nvr; ++i) {
        if (!manta_check_fixed(M(instance), fn, vr[i], manta_model_info.vr_seed, "Int32",
                               "noise_seed"))
            return fmi3Error;
    }
    for (i = 0; i < nvr; ++i) M(instance)->s.seed = values[i];
    if (nvr) manta_values_changed(M(instance));
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Boolean values[], size_t nValues) {
    static const char fn[] = "fmi3GetBoolean";
    size_t i;
    CHECK_ARRAYS(fn);
    if (!scalars(M(instance), fn, nvr, nValues)) return fmi3Error;
    for (i = 0; i < nvr; ++i) {
        if (vr[i] != manta_model_info.vr_noise_enabled)
            return manta_unknown_vr(M(instance), fn, vr[i], "Boolean"), fmi3Error;
        values[i] = M(instance)->s.noise_enabled ? fmi3True : fmi3False;
    }
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Boolean values[], size_t nValues) {
    static const char fn[] = "fmi3SetBoolean";
    size_t i;
    CHECK_ARRAYS(fn);
    if (!scalars(M(instance), fn, nvr, nValues)) return fmi3Error;
    for (i = 0; i < nvr; ++i) {
        if (!manta_check_fixed(M(instance), fn, vr[i], manta_model_info.vr_noise_enabled,
                               "Boolean", "noise_enabled"))
            return fmi3Error;
    }
    for (i = 0; i < nvr; ++i) M(instance)->s.noise_enabled = values[i] ? 1 : 0;
    if (nvr) manta_values_changed(M(instance));
    return fmi3OK;
}

/* The types this FMU has no variable of: any reference is unknown. */
static fmi3Status no_variables(fmi3Instance instance, const char *fn,
                               const fmi3ValueReference vr[], size_t nvr, const char *type) {
    if (!manta_allowed(M(instance), fn, ALL)) return fmi3Error;
    if (nvr == 0) return fmi3OK;
    return manta_unknown_vr(M(instance), fn, vr ? vr[0] : 0, type), fmi3Error;
}

#define NO_VARIABLES(Type, T)                                                                  \
    fmi3Status fmi3Get##Type(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, \
                             T values[], size_t nValues) {                                     \
        (void)values, (void)nValues;                                                           \
        return no_variables(instance, "fmi3Get" #Type, vr, nvr, #Type);                        \
    }                                                                                          \
    fmi3Status fmi3Set##Type(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, \
                             const T values[], size_t nValues) {                               \
        (void)values, (void)nValues;                                                           \
        return no_variables(instance, "fmi3Set" #Type, vr, nvr, #Type);                        \
    }

NO_VARIABLES(Float32, fmi3Float32)
NO_VARIABLES(Int8, fmi3Int8)
NO_VARIABLES(UInt8, fmi3UInt8)
NO_VARIABLES(Int16, fmi3Int16)
NO_VARIABLES(UInt16, fmi3UInt16)
NO_VARIABLES(UInt32, fmi3UInt32)
NO_VARIABLES(Int64, fmi3Int64)
NO_VARIABLES(UInt64, fmi3UInt64)
NO_VARIABLES(String, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)valueSizes, (void)values, (void)nValues;
    return no_variables(instance, "fmi3GetBinary", vr, nvr, "Binary");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    (void)valueSizes, (void)values, (void)nValues;
    return no_variables(instance, "fmi3SetBinary", vr, nvr, "Binary");
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Clock values[]) {
    (void)values;
    return no_variables(instance, "fmi3GetClock", vr, nvr, "Clock");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Clock values[]) {
    (void)values;
    return no_variables(instance, "fmi3SetClock", vr, nvr, "Clock");
}

/* ---- FMU state ---- */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    return S(manta_get_state(M(instance), "fmi3GetFMUState", FMUState));
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    return S(manta_set_state(M(instance), "fmi3SetFMUState", FMUState));
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    return S(manta_free_state(M(instance), FMUState));
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState,
                                      size_t *size) {
    (void)FMUState;
    if (instance == NULL || size == NULL) return fmi3Error;
    *size = manta_serialized_size(M(instance));
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size) {
    return S(manta_serialize(M(instance), "fmi3SerializeFMUState", FMUState, serializedState,
                             size));
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState) {
    return S(manta_deserialize(M(instance), "fmi3DeserializeFMUState", serializedState, size,
                               FMUState));
}

/* ---- derivatives: arrays expanded to component references for the core ---- */

/* The component references of `vr` (arrays expanded), allocated; NULL (logged) if one is
 * unknown or is time. `*total` receives their number. */
static fmi3ValueReference *expand(manta_instance *m, const char *fn,
                                  const fmi3ValueReference vr[], size_t nvr, size_t *total) {
    size_t i, k, n, c = 0;
    fmi3ValueReference *out;
    *total = 0;
    for (i = 0; i < nvr; ++i) {
        if (vr[i] == manta_fmi3_info.vr_time) {
            manta_log(m, fmi2Error, "logStatusError", "%s: time is not a known or unknown of "
                      "a derivative here; use inputs, outputs, tunable parameters and initial "
                      "states.", fn);
            return NULL;
        }
        n = n_values(m, fn, vr[i]);
        if (n == 0) return NULL;
        *total += n;
    }
    out = (fmi3ValueReference *)manta_alloc(&m->cb, *total ? *total : 1, sizeof *out);
    if (out == NULL) return NULL;
    for (i = 0; i < nvr; ++i) {
        n = n_values(m, fn, vr[i]);
        for (k = 0; k < n; ++k) out[c++] = vr[i] + (fmi3ValueReference)k;
    }
    return out;
}

typedef fmi2Status (*manta_derivative_fn)(manta_instance *, const char *,
                                          const fmi2ValueReference[], size_t,
                                          const fmi2ValueReference[], size_t, const double[],
                                          double[]);

/* Directional (adjoint = 0) or adjoint (adjoint = 1) derivative over FMI 3.0 arrays. */
static fmi3Status derivative(fmi3Instance instance, const char *fn, int adjoint,
                             const fmi3ValueReference unknowns[], size_t nUnknowns,
                             const fmi3ValueReference knowns[], size_t nKnowns,
                             const fmi3Float64 seed[], size_t nSeed,
                             fmi3Float64 sensitivity[], size_t nSensitivity) {
    manta_instance *m = M(instance);
    manta_derivative_fn core = adjoint ? manta_adjoint : manta_directional;
    if (m != NULL && m->s.kind == MANTA_KIND_ME) {
        if (adjoint) {
            manta_log(m, fmi2Error, "logStatusError", "%s: not provided for model exchange "
                      "(providesAdjointDerivatives = false there); use "
                      "fmi3GetDirectionalDerivative.", fn);
            return fmi3Error;
        }
        core = manta_me_directional;
    }
    fmi3ValueReference *u = NULL, *k = NULL;
    size_t nu = 0, nk = 0;
    fmi3Status status = fmi3Error;
    if (!manta_allowed(m, fn, ALL)) return fmi3Error;
    if ((nUnknowns > 0 && unknowns == NULL) || (nKnowns > 0 && knowns == NULL)) {
        manta_log(m, fmi2Error, "logStatusError", "%s: a NULL array was passed.", fn);
        return fmi3Error;
    }
    u = expand(m, fn, unknowns, nUnknowns, &nu);
    k = u ? expand(m, fn, knowns, nKnowns, &nk) : NULL;
    if (u && k) {
        size_t want_seed = adjoint ? nu : nk, want_sens = adjoint ? nk : nu;
        if (nSeed != want_seed || nSensitivity != want_sens) {
            manta_log(m, fmi2Error, "logStatusError",
                      "%s: nSeed = %lu and nSensitivity = %lu, but the %s hold %lu and the %s "
                      "%lu values (arrays count all their elements).", fn, (unsigned long)nSeed,
                      (unsigned long)nSensitivity, adjoint ? "unknowns" : "knowns",
                      (unsigned long)want_seed, adjoint ? "knowns" : "unknowns",
                      (unsigned long)want_sens);
        } else {
            status = S(core(m, fn, u, nu, k, nk, seed, sensitivity));
        }
    }
    manta_free(&m->cb, u);
    manta_free(&m->cb, k);
    return status;
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance,
                                        const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns,
                                        const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity) {
    return derivative(instance, "fmi3GetDirectionalDerivative", 0, unknowns, nUnknowns, knowns,
                      nKnowns, seed, nSeed, sensitivity, nSensitivity);
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity) {
    return derivative(instance, "fmi3GetAdjointDerivative", 1, unknowns, nUnknowns, knowns,
                      nKnowns, seed, nSeed, sensitivity, nSensitivity);
}

/* ---- what this FMU does not offer: fmi3Error with a message ---- */

static fmi3Status refuse(fmi3Instance instance, const char *fn, const char *why) {
    manta_log(M(instance), fmi2Error, "logStatusError", "%s: %s", fn, why);
    return fmi3Error;
}

#define NO_EVENTS "this FMU has no clocks, and its co-simulation has no event mode."

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference, (void)nDependencies;
    return refuse(instance, "fmi3GetNumberOfVariableDependencies", "not provided "
                  "(providesPerElementDependencies = false); read <ModelStructure>.");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent, (void)elementIndicesOfDependent, (void)independents;
    (void)elementIndicesOfIndependents, (void)dependencyKinds, (void)nDependencies;
    return refuse(instance, "fmi3GetVariableDependencies", "not provided "
                  "(providesPerElementDependencies = false); read <ModelStructure>.");
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    if (instance != NULL && M(instance)->s.kind == MANTA_KIND_ME)
        return S(manta_me_enter_event_mode(M(instance), "fmi3EnterEventMode"));
    return refuse(instance, "fmi3EnterEventMode", NO_EVENTS);
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    return refuse(instance, "fmi3EnterStepMode", NO_EVENTS);
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return refuse(instance, "fmi3EnterConfigurationMode", "this FMU has no structural "
                  "parameters.");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return refuse(instance, "fmi3ExitConfigurationMode", "this FMU has no structural "
                  "parameters.");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[],
                                    size_t nvr, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    (void)vr, (void)nvr, (void)orders, (void)values, (void)nValues;
    return refuse(instance, "fmi3GetOutputDerivatives", "not provided "
                  "(maxOutputDerivativeOrder = 0).");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                  size_t nvr, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    (void)vr, (void)nvr, (void)intervals, (void)qualifiers;
    return refuse(instance, "fmi3GetIntervalDecimal", NO_EVENTS);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                   size_t nvr, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions, (void)qualifiers;
    return refuse(instance, "fmi3GetIntervalFraction", NO_EVENTS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                               fmi3Float64 shifts[]) {
    (void)vr, (void)nvr, (void)shifts;
    return refuse(instance, "fmi3GetShiftDecimal", NO_EVENTS);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                size_t nvr, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    return refuse(instance, "fmi3GetShiftFraction", NO_EVENTS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                  size_t nvr, const fmi3Float64 intervals[]) {
    (void)vr, (void)nvr, (void)intervals;
    return refuse(instance, "fmi3SetIntervalDecimal", NO_EVENTS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                   size_t nvr, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    return refuse(instance, "fmi3SetIntervalFraction", NO_EVENTS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                               const fmi3Float64 shifts[]) {
    (void)vr, (void)nvr, (void)shifts;
    return refuse(instance, "fmi3SetShiftDecimal", NO_EVENTS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                size_t nvr, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    return refuse(instance, "fmi3SetShiftFraction", NO_EVENTS);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    return refuse(instance, "fmi3EvaluateDiscreteStates", NO_EVENTS);
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    manta_event_info info;
    fmi2Status status = manta_me_update(M(instance), "fmi3UpdateDiscreteStates", &info);
    if (status != fmi2OK) return S(status);
    if (discreteStatesNeedUpdate) *discreteStatesNeedUpdate = info.new_discrete_states_needed;
    if (terminateSimulation) *terminateSimulation = info.terminate;
    if (nominalsOfContinuousStatesChanged)
        *nominalsOfContinuousStatesChanged = info.nominals_changed;
    if (valuesOfContinuousStatesChanged) *valuesOfContinuousStatesChanged = info.values_changed;
    if (nextEventTimeDefined) *nextEventTimeDefined = info.next_time_defined;
    if (nextEventTime) *nextEventTime = info.next_time;
    return fmi3OK;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    return S(manta_me_enter_continuous(M(instance), "fmi3EnterContinuousTimeMode"));
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation) {
    int enter = 0, stop = 0;
    fmi2Status status;
    (void)noSetFMUStatePriorToCurrentPoint;
    status = manta_me_completed_step(M(instance), "fmi3CompletedIntegratorStep", &enter, &stop);
    if (enterEventMode) *enterEventMode = enter ? fmi3True : fmi3False;
    if (terminateSimulation) *terminateSimulation = stop ? fmi3True : fmi3False;
    return S(status);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    return S(manta_me_set_time(M(instance), "fmi3SetTime", time));
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    return S(manta_me_set_states(M(instance), "fmi3SetContinuousStates", continuousStates,
                                 nContinuousStates));
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    return S(manta_me_derivatives(M(instance), "fmi3GetContinuousStateDerivatives", derivatives,
                                  nContinuousStates));
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators) {
    (void)eventIndicators;
    if (!manta_allowed(M(instance), "fmi3GetEventIndicators", ALL)) return fmi3Error;
    if (nEventIndicators != 0)
        return refuse(instance, "fmi3GetEventIndicators", "this FMU has no event indicators "
                      "(its events are time events); pass nEventIndicators = 0.");
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    return S(manta_me_get_states(M(instance), "fmi3GetContinuousStates", continuousStates,
                                 nContinuousStates));
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    return S(manta_me_nominals(M(instance), "fmi3GetNominalsOfContinuousStates", nominals,
                               nContinuousStates));
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    if (!manta_allowed(M(instance), "fmi3GetNumberOfEventIndicators", ALL) ||
        nEventIndicators == NULL)
        return fmi3Error;
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    if (!manta_allowed(M(instance), "fmi3GetNumberOfContinuousStates", ALL) ||
        nContinuousStates == NULL)
        return fmi3Error;
    *nContinuousStates = M(instance)->s.kind == MANTA_KIND_ME ? (size_t)manta_me_info.nxc : 0;
    return fmi3OK;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference, (void)activationTime;
    return refuse(instance, "fmi3ActivateModelPartition", NO_EVENTS);
}
