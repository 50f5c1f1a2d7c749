/* A minimal FMI 2.0 co-simulation master in C, for any platform's binary of an FMU:
 * LoadLibrary/GetProcAddress on Windows (run under wine), dlopen/dlsym elsewhere (run natively
 * or under qemu-user). Built by test_build_platforms.py with the target's cross compiler.
 *
 *   fmi2_driver LIB GUID STEP N_STEPS OUT_VRS [VR=VALUE | bVR=0|1 ...]
 *
 * OUT_VRS is a comma-separated list of Real value references. VR=VALUE pairs set Reals (bVR=
 * Booleans) before fmi2ExitInitializationMode. Prints the outputs after each step as "%.17g"
 * numbers, one line per step; then restores the FMU state taken halfway (also through
 * serialised bytes), steps to the end again and prints "replay identical" when both replays
 * equal the first run.
 * Exit status: 0 ok, 1 a call failed (the message is on stderr), 2 usage. */
#include <stdarg.h>

#include "fmi2FunctionTypes.h"

#ifdef FMI2_DRIVER_NO_MAIN
#define DRIVER_NO_LOADER /* included by a statically linked master: it fills `api` itself */
#endif
#include "driver_common.h"

/* The FMI 2 functions the driver calls: X(name) for fmi2<name>. */
#define FMI2_DRIVER_FUNCTIONS(X)                                                          \
    X(Instantiate) X(FreeInstance) X(SetupExperiment) X(EnterInitializationMode)         \
    X(ExitInitializationMode) X(SetReal) X(SetBoolean) X(GetReal) X(DoStep) X(Terminate) \
    X(GetFMUstate) X(SetFMUstate) X(FreeFMUstate) X(SerializedFMUstateSize)              \
    X(SerializeFMUstate) X(DeSerializeFMUstate) X(GetVersion)

typedef struct {
#define FMI2_DRIVER_FIELD(name) fmi2##name##TYPE *name;
    FMI2_DRIVER_FUNCTIONS(FMI2_DRIVER_FIELD)
} api;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    va_list ap;
    (void)env;
    va_start(ap, message);
    fprintf(stderr, "[%s %d %s] ", name ? name : "", (int)status, category ? category : "");
    vfprintf(stderr, message, ap);
    fputc('\n', stderr);
    va_end(ap);
}

#ifndef FMI2_DRIVER_NO_MAIN
static int load(lib_handle h, api *f) {
#define FMI2_DRIVER_LOAD(name) DRIVER_LOAD(f, h, "fmi2", fmi2, name)
    FMI2_DRIVER_FUNCTIONS(FMI2_DRIVER_LOAD)
    return 1;
}
#endif

static size_t parse_vrs(const char *text, fmi2ValueReference *vrs) {
    size_t n = 0;
    const char *p = text;
    while (*p && n < MAX_OUT) {
        vrs[n++] = (fmi2ValueReference)strtoul(p, (char **)&p, 10);
        if (*p == ',') ++p;
    }
    return n;
}

/* Steps first..last-1 and writes outputs row by row into rows (n_out per step). */
static int run_steps(const api *f, fmi2Component c, double h, int first, int last,
                     const fmi2ValueReference *out, size_t n_out, double *rows) {
    int k;
    for (k = first; k < last; ++k) {
        CHECK(f->DoStep(c, k * h, h, fmi2True));
        CHECK(f->GetReal(c, out, n_out, rows + (size_t)k * n_out));
    }
    return 0;
}

/* Restore the state taken at step `half` (directly, then through serialised bytes) and
 * replay to the end; 0 when both replays give exactly the same rows. */
static int replay(const api *f, fmi2Component c, fmi2FMUstate state, double h, int half,
                  int steps, const fmi2ValueReference *out, size_t n_out, const double *rows) {
    size_t size = 0, n = (size_t)steps * n_out;
    double *again = (double *)calloc(n ? n : 1, sizeof(double));
    fmi2Byte *bytes;
    fmi2FMUstate copy = NULL;
    int pass, same = 1;
    CHECK(f->SerializedFMUstateSize(c, state, &size));
    bytes = (fmi2Byte *)malloc(size);
    CHECK(f->SerializeFMUstate(c, state, bytes, size));
    CHECK(f->DeSerializeFMUstate(c, bytes, size, &copy));
    for (pass = 0; pass < 2; ++pass) {
        CHECK(f->SetFMUstate(c, pass == 0 ? state : copy));
        if (run_steps(f, c, h, half, steps, out, n_out, again)) return 1;
        same = same && memcmp(again + (size_t)half * n_out, rows + (size_t)half * n_out,
                              sizeof(double) * (n - (size_t)half * n_out)) == 0;
    }
    CHECK(f->FreeFMUstate(c, &copy));
    free(bytes);
    free(again);
    return same ? 0 : 3;
}

static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

/* Instantiate, set up at t = 0, apply the VR=VALUE / bVR=0|1 settings, initialise; NULL (the
 * reason on stderr) when a call fails. */
static fmi2Component start(const api *f, const char *guid, char **sets, int n_sets) {
    fmi2Component c = f->Instantiate("driver", fmi2CoSimulation, guid, "", &callbacks, fmi2False,
                                     fmi2False);
    int i;
    if (c == NULL) return NULL;
    if (f->SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK ||
        f->EnterInitializationMode(c) != fmi2OK) return NULL;
    for (i = 0; i < n_sets; ++i) {
        int boolean = sets[i][0] == 'b';
        fmi2ValueReference vr = (fmi2ValueReference)strtoul(sets[i] + boolean, NULL, 10);
        const char *eq = strchr(sets[i], '=');
        fmi2Real v = eq ? strtod(eq + 1, NULL) : 0.0;
        fmi2Boolean b = v != 0.0 ? fmi2True : fmi2False;
        fmi2Status st = boolean ? f->SetBoolean(c, &vr, 1, &b) : f->SetReal(c, &vr, 1, &v);
        if (eq == NULL || st != fmi2OK) {
            fprintf(stderr, "cannot set %s\n", sets[i]);
            return NULL;
        }
    }
    if (f->ExitInitializationMode(c) != fmi2OK) return NULL;
    return c;
}

#ifndef FMI2_DRIVER_NO_MAIN
int main(int argc, char **argv) {
    fmi2ValueReference out[MAX_OUT];
    api f;
    lib_handle h;
    fmi2Component c;
    fmi2FMUstate state = NULL;
    double step, *rows;
    int steps, half, rc;
    size_t n_out;
    if (argc < 6) {
        fprintf(stderr, "usage: %s LIB GUID STEP N_STEPS OUT_VRS [VR=VALUE ...]\n", argv[0]);
        return 2;
    }
    step = strtod(argv[3], NULL);
    steps = atoi(argv[4]);
    n_out = parse_vrs(argv[5], out);
    if (steps < 2 || steps > MAX_STEPS || n_out == 0) return 2;
    h = lib_open(argv[1]);
    if (h == NULL) {
        fprintf(stderr, "cannot load %s\n", argv[1]);
        return 1;
    }
    if (!load(h, &f)) return 1;
    c = start(&f, argv[2], argv + 6, argc - 6);
    if (c == NULL) return 1;
    rows = (double *)calloc((size_t)steps * n_out, sizeof(double));
    half = steps / 2;
    if (run_steps(&f, c, step, 0, half, out, n_out, rows)) return 1;
    CHECK(f.GetFMUstate(c, &state));
    if (run_steps(&f, c, step, half, steps, out, n_out, rows)) return 1;
    print_rows("", rows, steps, n_out);
    rc = replay(&f, c, state, step, half, steps, out, n_out, rows);
    if (rc == 0) printf("replay identical\n");
    CHECK(f.FreeFMUstate(c, &state));
    CHECK(f.Terminate(c));
    f.FreeInstance(c);
    printf("fmi %s\n", f.GetVersion());
    free(rows);
    return rc;
}
#endif
