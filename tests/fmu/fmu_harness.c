/* Exercises every FMI function of an FMU's sources, linked statically, under AddressSanitizer
 * and UndefinedBehaviorSanitizer (see test_c_sanitize.py). argv: GUID, n_real, dt.
 * Exit status 0 when every call returned what it should; the sanitizers abort otherwise. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmu_expect.h"

static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c,
                   fmi2String m, ...) {
    (void)e; (void)n; (void)s; (void)c; (void)m;
}

static void run(const char *guid, unsigned n_real, double dt, const fmi2CallbackFunctions *cb) {
    fmi2Component c = fmi2Instantiate("h", fmi2CoSimulation, guid, "file:///tmp/a%20b", cb,
                                      fmi2False, fmi2True);
    fmi2ValueReference *vr = calloc(n_real, sizeof *vr), bad = 100000, seed = n_real,
                       noise = n_real + 1;
    double *v = calloc(n_real, sizeof *v), nan_ = NAN;
    fmi2Integer s7 = 7;
    fmi2Boolean on = fmi2True;
    fmi2FMUstate st = NULL, st2 = NULL;
    size_t size = 0, k;
    fmi2Byte *blob;
    for (k = 0; k < n_real; ++k) vr[k] = (fmi2ValueReference)k;
    EXPECT(c != NULL, 1);
    EXPECT(fmi2DoStep(c, 0.0, dt, fmi2True), fmi2Error);
    EXPECT(fmi2GetReal(c, vr, n_real, v), fmi2OK);
    EXPECT(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
    EXPECT(fmi2EnterInitializationMode(c), fmi2OK);
    EXPECT(fmi2SetInteger(c, &seed, 1, &s7), fmi2OK);
    EXPECT(fmi2SetBoolean(c, &noise, 1, &on), fmi2OK);
    EXPECT(fmi2GetReal(c, vr, n_real, v), fmi2OK);
    EXPECT(fmi2ExitInitializationMode(c), fmi2OK);
    EXPECT(fmi2SetReal(c, vr, 1, &nan_), fmi2Error);
    EXPECT(fmi2GetReal(c, &bad, 1, v), fmi2Error);
    EXPECT(fmi2DoStep(c, 0.0, 1.5 * dt, fmi2True), fmi2Error);
    EXPECT(fmi2DoStep(c, 0.0, -dt, fmi2True), fmi2Error);
    EXPECT(fmi2DoStep(c, 0.0, 3 * dt, fmi2True), fmi2OK);
    EXPECT(fmi2GetFMUstate(c, &st), fmi2OK);
    EXPECT(fmi2GetFMUstate(c, &st), fmi2OK); /* reuses the buffer */
    EXPECT(fmi2SerializedFMUstateSize(c, st, &size), fmi2OK);
    blob = malloc(size);
    EXPECT(fmi2SerializeFMUstate(c, st, blob, size), fmi2OK);
    EXPECT(fmi2SerializeFMUstate(c, st, blob, size - 1), fmi2Error);
    EXPECT(fmi2DeSerializeFMUstate(c, blob, size, &st2), fmi2OK);
    EXPECT(fmi2DeSerializeFMUstate(c, blob, size - 1, &st2), fmi2Error);
    EXPECT(fmi2DoStep(c, 3 * dt, dt, fmi2True), fmi2OK);
    EXPECT(fmi2SetFMUstate(c, st2), fmi2OK);
    EXPECT(fmi2DoStep(c, 3 * dt, dt, fmi2True), fmi2OK);
    EXPECT(fmi2FreeFMUstate(c, &st), fmi2OK);
    EXPECT(fmi2FreeFMUstate(c, &st2), fmi2OK);
    EXPECT(fmi2GetReal(c, vr, n_real, v), fmi2OK);
    EXPECT(fmi2GetString(c, &bad, 1, NULL), fmi2Error);
    EXPECT(fmi2SetString(c, NULL, 0, NULL), fmi2OK);
    EXPECT(fmi2GetDirectionalDerivative(c, NULL, 0, NULL, 0, NULL, NULL), fmi2OK); /* empty */
    EXPECT(fmi2GetDirectionalDerivative(c, vr, n_real, vr, n_real, v, v), fmi2Error);
    EXPECT(fmi2SetRealInputDerivatives(c, NULL, 0, NULL, NULL), fmi2Error);
    EXPECT(fmi2GetRealOutputDerivatives(c, NULL, 0, NULL, NULL), fmi2Error);
    EXPECT(fmi2CancelStep(c), fmi2Error);
    EXPECT(fmi2SetDebugLogging(c, fmi2True, 0, NULL), fmi2OK);
    EXPECT(fmi2Terminate(c), fmi2OK);
    EXPECT(fmi2Reset(c), fmi2OK);
    EXPECT(fmi2DoStep(NULL, 0.0, dt, fmi2True), fmi2Error);
    fmi2FreeInstance(c);
    EXPECT(fmi2Instantiate("h", fmi2CoSimulation, "{wrong}", "", cb, fmi2False, fmi2False) ==
               NULL, 1);
    {   /* model exchange: NULL for a co-simulation-only FMU; its calls: test_c_fuzz_me.py */
        fmi2Component me = fmi2Instantiate("h", fmi2ModelExchange, guid, "", cb, fmi2False,
                                           fmi2False);
        if (me != NULL) fmi2FreeInstance(me);
    }
    free(blob);
    free(vr);
    free(v);
}

int main(int argc, char **argv) {
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    unsigned n_real = (unsigned)atoi(argv[2]);
    double dt = atof(argv[3]);
    int i;
    if (argc != 4) return 2;
    for (i = 0; i < 20; ++i) run(argv[1], n_real, dt, &cb);
    printf("%s %s\n", fmi2GetVersion(), fmi2GetTypesPlatform());
    return failures ? 1 : 0;
}
