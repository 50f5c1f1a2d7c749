/* Exercises the FMI 3.0 functions of an FMU's sources, linked statically, under AddressSanitizer
 * and UndefinedBehaviorSanitizer (see test_c_fmi3_sanitize.py).
 * argv: token dt out n_out in n_in start n_start (value references and array sizes).
 * Exit status 0 when every call returned what it should; the sanitizers abort otherwise. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "fmu_expect.h"


static void logger(fmi3InstanceEnvironment e, fmi3Status s, fmi3String c, fmi3String m) {
    (void)e; (void)s; (void)c;
    if (m == NULL || strlen(m) == 0) ++failures; /* every refusal says why */
}

static void run(const char *token, double dt, fmi3ValueReference out, size_t n_out,
                fmi3ValueReference in, size_t n_in, fmi3ValueReference start, size_t n_start) {
    fmi3Instance c = fmi3InstantiateCoSimulation("h", token, "/tmp/a b/", 0, 1, 0, 0, NULL, 0,
                                                 NULL, logger, NULL);
    fmi3ValueReference knowns[2] = {in, start}, bad = 100000;
    size_t n_known = n_in + n_start, size = 0;
    double *y = calloc(n_out, sizeof *y), *seed = calloc(n_known, sizeof *seed);
    double *sens = calloc(n_known > n_out ? n_known : n_out, sizeof *sens), nan_ = NAN;
    double *x = calloc(n_start, sizeof *x);
    fmi3FMUState st = NULL, st2 = NULL;
    fmi3Byte *blob;
    size_t k;
    for (k = 0; k < n_known; ++k) seed[k] = 1.0 + (double)k;
    EXPECT(c != NULL, 1);
    EXPECT(fmi3DoStep(c, 0.0, dt, 1, NULL, NULL, NULL, NULL), fmi3Error);
    EXPECT(fmi3GetFloat64(c, &out, 1, y, n_out), fmi3OK);
    EXPECT(fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0), fmi3OK);
    for (k = 0; k < n_start; ++k) x[k] = 0.3 + 0.1 * (double)k;
    EXPECT(fmi3SetFloat64(c, &start, 1, x, n_start), fmi3OK);
    EXPECT(fmi3SetFloat64(c, &start, 1, x, n_start + 1), fmi3Error);
    EXPECT(fmi3GetDirectionalDerivative(c, &out, 1, knowns, 2, seed, n_known, sens, n_out),
           fmi3OK);
    EXPECT(fmi3GetAdjointDerivative(c, &out, 1, knowns, 2, seed, n_out, sens, n_known), fmi3OK);
    EXPECT(fmi3GetAdjointDerivative(c, &out, 1, knowns, 2, seed, n_out, sens, 0), fmi3Error);
    EXPECT(fmi3GetDirectionalDerivative(c, &bad, 1, knowns, 2, seed, n_known, sens, n_out),
           fmi3Error);
    EXPECT(fmi3GetDirectionalDerivative(c, NULL, 0, NULL, 0, NULL, 0, NULL, 0), fmi3OK);
    EXPECT(fmi3ExitInitializationMode(c), fmi3OK);
    EXPECT(fmi3GetDirectionalDerivative(c, &out, 1, &in, 1, seed, n_in, sens, n_out), fmi3OK);
    EXPECT(fmi3SetFloat64(c, &in, 1, &nan_, 1), fmi3Error); /* NaN, or too few values */
    EXPECT(fmi3GetFloat64(c, &bad, 1, y, 1), fmi3Error);
    EXPECT(fmi3DoStep(c, 0.0, 1.5 * dt, 1, NULL, NULL, NULL, NULL), fmi3Error);
    EXPECT(fmi3DoStep(c, 0.0, 3 * dt, 1, NULL, NULL, NULL, NULL), fmi3OK);
    EXPECT(fmi3GetFMUState(c, &st), fmi3OK);
    EXPECT(fmi3GetFMUState(c, &st), fmi3OK);
    EXPECT(fmi3SerializedFMUStateSize(c, st, &size), fmi3OK);
    blob = malloc(size);
    EXPECT(fmi3SerializeFMUState(c, st, blob, size), fmi3OK);
    EXPECT(fmi3SerializeFMUState(c, st, blob, size - 1), fmi3Error);
    EXPECT(fmi3DeserializeFMUState(c, blob, size, &st2), fmi3OK);
    EXPECT(fmi3DeserializeFMUState(c, blob, size - 1, &st2), fmi3Error);
    blob[9] ^= 0x5A;
    EXPECT(fmi3DeserializeFMUState(c, blob, size, &st2), fmi3Error);
    EXPECT(fmi3SetFMUState(c, st2), fmi3OK);
    EXPECT(fmi3FreeFMUState(c, &st), fmi3OK);
    EXPECT(fmi3FreeFMUState(c, &st2), fmi3OK);
    EXPECT(fmi3EnterEventMode(c), fmi3Error);
    EXPECT(fmi3GetClock(c, &bad, 1, NULL), fmi3Error);
    EXPECT(fmi3SetDebugLogging(c, 1, 0, NULL), fmi3OK);
    EXPECT(fmi3Terminate(c), fmi3OK);
    EXPECT(fmi3Reset(c), fmi3OK);
    EXPECT(fmi3DoStep(NULL, 0.0, dt, 1, NULL, NULL, NULL, NULL), fmi3Error);
    fmi3FreeInstance(c);
    EXPECT(fmi3InstantiateCoSimulation("h", "{wrong}", "", 0, 0, 0, 0, NULL, 0, NULL, logger,
                                       NULL) == NULL, 1);
    EXPECT(fmi3InstantiateCoSimulation("h", token, "", 0, 0, 1, 0, NULL, 0, NULL, logger,
                                       NULL) == NULL, 1);
    {   /* model exchange: NULL for a co-simulation-only FMU; its calls: test_c_fuzz_me.py */
        fmi3Instance me = fmi3InstantiateModelExchange("h", token, "", 0, 0, NULL, logger);
        if (me != NULL) fmi3FreeInstance(me);
    }
    free(blob);
    free(y);
    free(seed);
    free(sens);
    free(x);
}

int main(int argc, char **argv) {
    int i;
    if (argc != 9) return 2;
    for (i = 0; i < 20; ++i)
        run(argv[1], atof(argv[2]), (fmi3ValueReference)atoi(argv[3]), (size_t)atol(argv[4]),
            (fmi3ValueReference)atoi(argv[5]), (size_t)atol(argv[6]),
            (fmi3ValueReference)atoi(argv[7]), (size_t)atol(argv[8]));
    printf("%s\n", fmi3GetVersion());
    return failures ? 1 : 0;
}
