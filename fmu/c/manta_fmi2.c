/* manta FMU: the FMI 2.0 common, co-simulation and model-exchange functions, a thin adapter
 * over the shared
 * core (manta_api.h): lifecycle and stepping in manta_instance.c, values in manta_values.c,
 * FMU state in manta_state.c, derivatives in manta_derivatives.c. */
#include <stddef.h>

#include "manta_api.h"

#define ALL MANTA_ANY_LIVE
#define M(c) ((manta_instance *)(c))

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    (void)nCategories;
    (void)categories;
    if (c == NULL) return fmi2Error;
    M(c)->logging = loggingOn ? 1 : 0;
    return fmi2OK;
}

const manta_api manta_api_info = {
    "FMI 2.0 co-simulation calling sequence: fmi2Instantiate, fmi2SetupExperiment, "
    "fmi2EnterInitializationMode, fmi2ExitInitializationMode, fmi2DoStep..., fmi2Terminate",
    "call fmi2Reset, fmi2SetFMUstate or fmi2FreeInstance",
    "fmi2ExitInitializationMode",
    "fmi2Reset",
    "fmi2SerializedFMUstateSize",
};

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    manta_instance *m;
    (void)visible;
    if (fmuType == fmi2ModelExchange && manta_me_info.dynamics == NULL && instanceName != NULL &&
        instanceName[0] != '\0') {
        manta_log_cb(functions, instanceName, "fmi2Instantiate: this FMU was exported for "
                     "co-simulation only; model exchange was requested. Instantiate it as "
                     "co-simulation, or export it with kinds=('cs', 'me').");
        return NULL;
    }
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
        manta_log_cb(functions, instanceName, "fmi2Instantiate: fmuType = %d is neither "
                     "fmi2ModelExchange nor fmi2CoSimulation.", (int)fmuType);
        return NULL;
    }
    m = manta_instantiate("fmi2Instantiate", instanceName, fmuGUID, fmuResourceLocation,
                          functions, loggingOn);
    if (m != NULL && fmuType == fmi2ModelExchange) m->s.kind = MANTA_KIND_ME;
    return m;
}

void fmi2FreeInstance(fmi2Component c) { manta_free_instance(M(c)); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined,
                               fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    return manta_setup_experiment(M(c), "fmi2SetupExperiment", startTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    return manta_enter_initialization(M(c), "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    return manta_exit_initialization(M(c), "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c) { return manta_terminate(M(c), "fmi2Terminate"); }

fmi2Status fmi2Reset(fmi2Component c) { return manta_reset(M(c), "fmi2Reset"); }

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    return manta_do_step(M(c), "fmi2DoStep", currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    manta_log(M(c), fmi2Error, "logStatusError",
              "fmi2CancelStep: doStep always completes synchronously (canRunAsynchronuously = "
              "false); there is nothing to cancel.");
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)c;
    (void)s;
    if (value) *value = fmi2OK;
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    manta_instance *m = M(c);
    if (m == NULL || value == NULL) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) {
        *value = manta_time(m);
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)c;
    (void)s;
    (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    if (c == NULL || value == NULL) return fmi2Error;
    if (s == fmi2Terminated) {
        *value = fmi2False;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)c;
    (void)s;
    (void)value;
    return fmi2Discard;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    manta_log(M(c), fmi2Error, "logStatusError",
              "fmi2SetRealInputDerivatives: inputs are latched, not interpolated "
              "(canInterpolateInputs = false).");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[], fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    manta_log(M(c), fmi2Error, "logStatusError",
              "fmi2GetRealOutputDerivatives: not provided (maxOutputDerivativeOrder = 0).");
    return fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    if (c != NULL && M(c)->s.kind == MANTA_KIND_ME)
        return manta_me_directional(M(c), "fmi2GetDirectionalDerivative", vUnknown_ref,
                                    nUnknown, vKnown_ref, nKnown, dvKnown, dvUnknown);
    return manta_directional(M(c), "fmi2GetDirectionalDerivative", vUnknown_ref, nUnknown,
                             vKnown_ref, nKnown, dvKnown, dvUnknown);
}

/* Model exchange (manta_me.c) */

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    return manta_me_enter_event_mode(M(c), "fmi2EnterEventMode");
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *fmi2eventInfo) {
    manta_event_info info;
    fmi2Status status = manta_me_update(M(c), "fmi2NewDiscreteStates", &info);
    if (status != fmi2OK || fmi2eventInfo == NULL) return status == fmi2OK ? fmi2Error : status;
    fmi2eventInfo->newDiscreteStatesNeeded = info.new_discrete_states_needed ? fmi2True : fmi2False;
    fmi2eventInfo->terminateSimulation = info.terminate ? fmi2True : fmi2False;
    fmi2eventInfo->nominalsOfContinuousStatesChanged = info.nominals_changed ? fmi2True : fmi2False;
    fmi2eventInfo->valuesOfContinuousStatesChanged = info.values_changed ? fmi2True : fmi2False;
    fmi2eventInfo->nextEventTimeDefined = info.next_time_defined ? fmi2True : fmi2False;
    fmi2eventInfo->nextEventTime = info.next_time;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    return manta_me_enter_continuous(M(c), "fmi2EnterContinuousTimeMode");
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    int enter = 0, stop = 0;
    fmi2Status status;
    (void)noSetFMUStatePriorToCurrentPoint;
    status = manta_me_completed_step(M(c), "fmi2CompletedIntegratorStep", &enter, &stop);
    if (enterEventMode) *enterEventMode = enter ? fmi2True : fmi2False;
    if (terminateSimulation) *terminateSimulation = stop ? fmi2True : fmi2False;
    return status;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    return manta_me_set_time(M(c), "fmi2SetTime", time);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    return manta_me_set_states(M(c), "fmi2SetContinuousStates", x, nx);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    return manta_me_derivatives(M(c), "fmi2GetDerivatives", derivatives, nx);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    (void)eventIndicators;
    if (c == NULL) return fmi2Error;
    if (ni != 0) {
        manta_log(M(c), fmi2Error, "logStatusError", "fmi2GetEventIndicators: ni = %lu; this "
                  "FMU has no event indicators (its events are time events).",
                  (unsigned long)ni);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    return manta_me_get_states(M(c), "fmi2GetContinuousStates", x, nx);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    return manta_me_nominals(M(c), "fmi2GetNominalsOfContinuousStates", x_nominal, nx);
}

/* Values: Reals are component references already; the other types are the two noise switches. */

#define CHECK_ARRAYS(fn)                                                                       \
    if (!manta_allowed(M(c), fn, ALL)) return fmi2Error;                                      \
    if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    size_t i;
    CHECK_ARRAYS("fmi2GetReal");
    for (i = 0; i < nvr; ++i) {
        if (manta_get_real(M(c), "fmi2GetReal", vr[i], &value[i]) != fmi2OK) return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    size_t i;
    CHECK_ARRAYS("fmi2SetReal");
    for (i = 0; i < nvr; ++i) {
        if (!manta_check_real(M(c), "fmi2SetReal", vr[i], value[i])) return fmi2Error;
    }
    for (i = 0; i < nvr; ++i) manta_put_real(M(c), vr[i], value[i]);
    manta_values_changed(M(c));
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    size_t i;
    CHECK_ARRAYS("fmi2GetInteger");
    for (i = 0; i < nvr; ++i) {
        if (vr[i] != manta_model_info.vr_seed)
            return manta_unknown_vr(M(c), "fmi2GetInteger", vr[i], "Integer"), fmi2Error;
        value[i] = M(c)->s.seed;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    size_t i;
    CHECK_ARRAYS("fmi2SetInteger");
    for (i = 0; i < nvr; ++i) {
        if (!manta_check_fixed(M(c), "fmi2SetInteger", vr[i], manta_model_info.vr_seed,
                               "Integer", "noise_seed"))
            return fmi2Error;
    }
    for (i = 0; i < nvr; ++i) M(c)->s.seed = value[i];
    if (nvr) manta_values_changed(M(c));
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    size_t i;
    CHECK_ARRAYS("fmi2GetBoolean");
    for (i = 0; i < nvr; ++i) {
        if (vr[i] != manta_model_info.vr_noise_enabled)
            return manta_unknown_vr(M(c), "fmi2GetBoolean", vr[i], "Boolean"), fmi2Error;
        value[i] = M(c)->s.noise_enabled ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    size_t i;
    CHECK_ARRAYS("fmi2SetBoolean");
    for (i = 0; i < nvr; ++i) {
        if (!manta_check_fixed(M(c), "fmi2SetBoolean", vr[i], manta_model_info.vr_noise_enabled,
                               "Boolean", "noise_enabled"))
            return fmi2Error;
    }
    for (i = 0; i < nvr; ++i) M(c)->s.noise_enabled = value[i] ? 1 : 0;
    if (nvr) manta_values_changed(M(c));
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    (void)value;
    if (!manta_allowed(M(c), "fmi2GetString", ALL)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    return manta_unknown_vr(M(c), "fmi2GetString", vr ? vr[0] : 0, "String"), fmi2Error;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    (void)value;
    if (!manta_allowed(M(c), "fmi2SetString", ALL)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    return manta_unknown_vr(M(c), "fmi2SetString", vr ? vr[0] : 0, "String"), fmi2Error;
}

/* FMU state */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    return manta_get_state(M(c), "fmi2GetFMUstate", FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    return manta_set_state(M(c), "fmi2SetFMUstate", FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    return manta_free_state(M(c), FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate;
    if (c == NULL || size == NULL) return fmi2Error;
    *size = manta_serialized_size(M(c));
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    return manta_serialize(M(c), "fmi2SerializeFMUstate", FMUstate,
                           (unsigned char *)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    return manta_deserialize(M(c), "fmi2DeSerializeFMUstate",
                             (const unsigned char *)serializedState, size, FMUstate);
}
