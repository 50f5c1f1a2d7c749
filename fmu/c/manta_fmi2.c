/* manta FMU: the FMI 2.0 common and co-simulation functions (lifecycle, stepping, status).
 * Value access is in manta_values.c, FMU state in manta_state.c. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "manta_fmu.h"

#define ALL MANTA_ANY_LIVE
#define P(x) MANTA_PHASE(MANTA_##x)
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

/* Logging before an instance exists (fmi2Instantiate's refusals). */
static void log_bare(const fmi2CallbackFunctions *cb, fmi2String name, const char *fmt, ...) {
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

static int allocate_buffers(manta_instance *m) {
    const manta_model *md = &manta_model_info;
    const fmi2CallbackFunctions *cb = &m->cb;
    casadi_int a1, r1, i1, w1, a2, r2, i2, w2;
    size_t off = 0;
    manta_step_work(&a1, &r1, &i1, &w1);
    manta_outputs_work(&a2, &r2, &i2, &w2);
    m->n_vals = 2 * (size_t)md->nx + 2 * (size_t)md->nu + (size_t)md->ny + (size_t)md->np;
    m->vals = (double *)manta_alloc(cb, m->n_vals, sizeof(double));
    m->x_next = (double *)manta_alloc(cb, at_least_1(md->nx), sizeof(double));
    m->y_fresh = (double *)manta_alloc(cb, at_least_1(md->ny), sizeof(double));
    m->noise = (double *)manta_alloc(cb, at_least_1(md->nw), sizeof(double));
    m->t_buf = (double *)manta_alloc(cb, 1, sizeof(double));
    m->arg = (const casadi_real **)manta_alloc(cb, (size_t)(a1 > a2 ? a1 : a2) + 5,
                                               sizeof(casadi_real *));
    m->res = (casadi_real **)manta_alloc(cb, (size_t)(r1 > r2 ? r1 : r2) + 2,
                                         sizeof(casadi_real *));
    m->iw = (casadi_int *)manta_alloc(cb, (size_t)(i1 > i2 ? i1 : i2) + 1, sizeof(casadi_int));
    m->work = (casadi_real *)manta_alloc(cb, (size_t)(w1 > w2 ? w1 : w2) + 1,
                                         sizeof(casadi_real));
    if (!m->vals || !m->x_next || !m->y_fresh || !m->noise || !m->t_buf || !m->arg || !m->res ||
        !m->iw || !m->work) {
        return 0;
    }
    m->x = m->vals + off; off += (size_t)md->nx;
    m->x_start = m->vals + off; off += (size_t)md->nx;
    m->u = m->vals + off; off += (size_t)md->nu;
    m->u_latched = m->vals + off; off += (size_t)md->nu;
    m->y = m->vals + off; off += (size_t)md->ny;
    m->p = m->vals + off;
    return 1;
}

static void free_instance(manta_instance *m) {
    fmi2CallbackFunctions cb = m->cb;
    manta_free(&cb, m->vals);
    manta_free(&cb, m->x_next);
    manta_free(&cb, m->y_fresh);
    manta_free(&cb, m->noise);
    manta_free(&cb, m->t_buf);
    manta_free(&cb, (void *)m->arg);
    manta_free(&cb, m->res);
    manta_free(&cb, m->iw);
    manta_free(&cb, m->work);
    manta_free(&cb, m->name);
    manta_free(&cb, m->resource_dir);
    manta_free(&cb, m);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    const manta_model *md = &manta_model_info;
    manta_instance *m;
    (void)visible;
    if (instanceName == NULL || instanceName[0] == '\0') {
        log_bare(functions, instanceName, "fmi2Instantiate: the instance name must be a non-empty "
                 "string.");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        log_bare(functions, instanceName, "fmi2Instantiate: this FMU supports only fmi2CoSimulation;"
                 " model exchange was requested. Instantiate it as co-simulation.");
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, md->guid) != 0) {
        log_bare(functions, instanceName, "fmi2Instantiate: wrong GUID %s; this binary belongs to "
                 "the modelDescription.xml with guid %s (the FMU was re-exported or its files "
                 "mixed up).", fmuGUID ? fmuGUID : "(null)", md->guid);
        return NULL;
    }
    m = (manta_instance *)manta_alloc(functions, 1, sizeof(manta_instance));
    if (m == NULL) {
        log_bare(functions, instanceName, "fmi2Instantiate: out of memory.");
        return NULL;
    }
    memset(m, 0, sizeof *m);
    if (functions != NULL) m->cb = *functions;
    m->logging = loggingOn ? 1 : 0;
    m->name = (char *)manta_alloc(functions, strlen(instanceName) + 1, 1);
    if (m->name == NULL || !allocate_buffers(m)) {
        log_bare(functions, instanceName, "fmi2Instantiate: out of memory.");
        free_instance(m);
        return NULL;
    }
    strcpy(m->name, instanceName);
    m->resource_dir = manta_uri_to_path(functions, fmuResourceLocation);
    manta_defaults(m);
    m->s.phase = MANTA_INSTANTIATED;
    manta_log(m, fmi2OK, "logEvents", "instantiated %s (dt = %g s), resources at '%s'",
              md->model_identifier, md->dt, m->resource_dir ? m->resource_dir : "");
    return m;
}

void fmi2FreeInstance(fmi2Component c) {
    if (c == NULL) return;
    free_instance(M(c));
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined,
                               fmi2Real stopTime) {
    manta_instance *m = M(c);
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (!manta_allowed(m, "fmi2SetupExperiment", P(INSTANTIATED))) return fmi2Error;
    if (!isfinite(startTime)) {
        manta_log(m, fmi2Error, "logStatusError",
                  "fmi2SetupExperiment: startTime = %g is not finite; pass a finite start time.",
                  startTime);
        return fmi2Error;
    }
    m->s.t0 = startTime;
    m->s.initialized = 0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    manta_instance *m = M(c);
    if (!manta_allowed(m, "fmi2EnterInitializationMode", P(INSTANTIATED))) return fmi2Error;
    m->s.phase = MANTA_INIT_MODE;
    m->s.initialized = 0;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    manta_instance *m = M(c);
    if (!manta_allowed(m, "fmi2ExitInitializationMode", P(INIT_MODE))) return fmi2Error;
    if (!manta_initialize(m)) {
        m->s.phase = MANTA_ERROR;
        return fmi2Error;
    }
    m->s.phase = MANTA_STEP_COMPLETE;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    manta_instance *m = M(c);
    if (!manta_allowed(m, "fmi2Terminate", P(STEP_COMPLETE))) return fmi2Error;
    m->s.phase = MANTA_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    manta_instance *m = M(c);
    if (!manta_allowed(m, "fmi2Reset", ALL)) return fmi2Error;
    manta_defaults(m);
    m->s.phase = MANTA_INSTANTIATED;
    return fmi2OK;
}

/* The most ticks one fmi2DoStep may run: far beyond any real step, far below 2^63. */
#define MANTA_MAX_STEP_TICKS 1e12

/* Number of ticks in a communication step h, or -1 (logged) if h is not a whole number. */
static long long step_ticks(manta_instance *m, fmi2Real t, fmi2Real h) {
    const manta_model *md = &manta_model_info;
    double dt = md->dt, k, tol, now = m->s.t0 + (double)m->s.n * dt;
    if (!isfinite(h) || h <= 0.0) {
        manta_log(m, fmi2Error, "logStatusError",
                  "fmi2DoStep: communicationStepSize = %g; it must be a positive multiple of the "
                  "FMU's fixed step dt = %.17g s.", h, dt);
        return -1;
    }
    k = floor(h / dt + 0.5);
    if (k > MANTA_MAX_STEP_TICKS) {
        manta_log(m, fmi2Error, "logStatusError",
                  "fmi2DoStep: communicationStepSize = %g s is %.3g ticks of dt = %.17g s, more "
                  "than one call may run (%.0f); step in smaller pieces.", h, k, dt,
                  MANTA_MAX_STEP_TICKS);
        return -1;
    }
    if (k < 1.0 || fabs(k * dt - h) > 1e-9 * h) {
        manta_log(m, fmi2Error, "logStatusError",
                  "fmi2DoStep: communicationStepSize = %.17g s is not a whole number of ticks of "
                  "dt = %.17g s (%.6f ticks); use a multiple of dt such as %.17g s.", h, dt, h / dt,
                  (k < 1.0 ? 1.0 : k) * dt);
        return -1;
    }
    /* The tolerance grows with |now| (masters sum their step sizes) but never reaches half a
     * tick, so a master can not silently skip or repeat ticks. */
    tol = fmin(0.25 * dt, 1e-6 * dt + 1e-9 * fabs(now));
    if (!isfinite(t) || !isfinite(now) || !(fabs(t - now) <= tol)) {
        manta_log(m, fmi2Error, "logStatusError",
                  "fmi2DoStep: currentCommunicationPoint = %.17g s but the FMU is at t = %.17g s; "
                  "step from the time of the last step's end (or restore an FMU state).", t, now);
        return -1;
    }
    return (long long)k;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    manta_instance *m = M(c);
    long long k;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!manta_allowed(m, "fmi2DoStep", P(STEP_COMPLETE))) return fmi2Error;
    k = step_ticks(m, currentCommunicationPoint, communicationStepSize);
    if (k < 0) return fmi2Error;
    if (manta_do_ticks(m, (uint64_t)k) != fmi2OK) {
        m->s.phase = MANTA_ERROR;
        return fmi2Error;
    }
    return fmi2OK;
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
        *value = m->s.t0 + (double)m->s.n * manta_model_info.dt;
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
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    manta_log(M(c), fmi2Error, "logStatusError",
              "fmi2GetDirectionalDerivative: not provided (providesDirectionalDerivative = "
              "false); differentiate the manta tick in Python instead.");
    return fmi2Error;
}
