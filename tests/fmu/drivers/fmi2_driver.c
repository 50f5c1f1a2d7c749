/* A minimal FMI 2.0 co-simulation master in C, for any platform's binary of an FMU:
 * LoadLibrary/GetProcAddress on Windows (run under wine), dlopen/dlsym elsewhere (run natively
 * or under qemu-user). Built by test_fmu_platforms.py with the target's cross compiler.
 *
 *   fmi2_driver LIB GUID STEP N_STEPS OUT_VRS [VR=VALUE | bVR=0|1 ...]
 *
 * OUT_VRS is a comma-separated list of Real value references. VR=VALUE pairs set Reals (bVR=
 * Booleans) before fmi2ExitInitializationMode. Prints the outputs after each step as "%.17g" numbers, one line
 * per step; then restores the FMU state taken halfway (also through serialised bytes), steps
 * to the end again and prints "replay identical" when both replays equal the first run.
 * Exit status: 0 ok, 1 a call failed (the message is on stderr), 2 usage. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

#ifdef _WIN32
#include <windows.h>
typedef HMODULE lib_handle;
static lib_handle lib_open(const char *path) { return LoadLibraryA(path); }
static void *lib_sym(lib_handle h, const char *name) { return (void *)GetProcAddress(h, name); }
static void lib_close(lib_handle h) { FreeLibrary(h); }
#else
#include <dlfcn.h>
typedef void *lib_handle;
static lib_handle lib_open(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *lib_sym(lib_handle h, const char *name) { return dlsym(h, name); }
static void lib_close(lib_handle h) { dlclose(h); }
#endif

#define MAX_OUT 256
#define MAX_STEPS 100000

typedef struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2SetRealTYPE *set_real;
    fmi2SetBooleanTYPE *set_boolean;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
    fmi2TerminateTYPE *terminate;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *state_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
    fmi2GetVersionTYPE *version;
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

static int load(lib_handle h, api *f) {
    struct { const char *name; void **slot; } syms[] = {
        {"fmi2Instantiate", (void **)&f->instantiate},
        {"fmi2FreeInstance", (void **)&f->free_instance},
        {"fmi2SetupExperiment", (void **)&f->setup},
        {"fmi2EnterInitializationMode", (void **)&f->enter_init},
        {"fmi2ExitInitializationMode", (void **)&f->exit_init},
        {"fmi2SetReal", (void **)&f->set_real},
        {"fmi2SetBoolean", (void **)&f->set_boolean},
        {"fmi2GetReal", (void **)&f->get_real},
        {"fmi2DoStep", (void **)&f->do_step},
        {"fmi2Terminate", (void **)&f->terminate},
        {"fmi2GetFMUstate", (void **)&f->get_state},
        {"fmi2SetFMUstate", (void **)&f->set_state},
        {"fmi2FreeFMUstate", (void **)&f->free_state},
        {"fmi2SerializedFMUstateSize", (void **)&f->state_size},
        {"fmi2SerializeFMUstate", (void **)&f->serialize},
        {"fmi2DeSerializeFMUstate", (void **)&f->deserialize},
        {"fmi2GetVersion", (void **)&f->version},
    };
    size_t i;
    for (i = 0; i < sizeof syms / sizeof syms[0]; ++i) {
        *syms[i].slot = lib_sym(h, syms[i].name);
        if (*syms[i].slot == NULL) {
            fprintf(stderr, "missing symbol %s\n", syms[i].name);
            return 0;
        }
    }
    return 1;
}

#define CHECK(call)                                                                 \
    do {                                                                            \
        fmi2Status st_ = (call);                                                    \
        if (st_ != fmi2OK) {                                                        \
            fprintf(stderr, "line %d: %s returned %d\n", __LINE__, #call, (int)st_); \
            return 1;                                                               \
        }                                                                           \
    } while (0)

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
        CHECK(f->do_step(c, k * h, h, fmi2True));
        CHECK(f->get_real(c, out, n_out, rows + (size_t)k * n_out));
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
    CHECK(f->state_size(c, state, &size));
    bytes = (fmi2Byte *)malloc(size);
    CHECK(f->serialize(c, state, bytes, size));
    CHECK(f->deserialize(c, bytes, size, &copy));
    for (pass = 0; pass < 2; ++pass) {
        CHECK(f->set_state(c, pass == 0 ? state : copy));
        if (run_steps(f, c, h, half, steps, out, n_out, again)) return 1;
        same = same && memcmp(again + (size_t)half * n_out, rows + (size_t)half * n_out,
                              sizeof(double) * (n - (size_t)half * n_out)) == 0;
    }
    CHECK(f->free_state(c, &copy));
    free(bytes);
    free(again);
    return same ? 0 : 3;
}

int main(int argc, char **argv) {
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference out[MAX_OUT];
    api f;
    lib_handle h;
    fmi2Component c;
    fmi2FMUstate state = NULL;
    double step, *rows;
    int steps, half, i, rc;
    size_t n_out, j;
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
    c = f.instantiate("driver", fmi2CoSimulation, argv[2], "", &cb, fmi2False, fmi2False);
    if (c == NULL) return 1;
    CHECK(f.setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    CHECK(f.enter_init(c));
    for (i = 6; i < argc; ++i) {
        int boolean = argv[i][0] == 'b';
        fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[i] + boolean, NULL, 10);
        const char *eq = strchr(argv[i], '=');
        fmi2Real v;
        fmi2Boolean b;
        if (eq == NULL) return 2;
        v = strtod(eq + 1, NULL);
        b = v != 0.0 ? fmi2True : fmi2False;
        if (boolean) {
            CHECK(f.set_boolean(c, &vr, 1, &b));
        } else {
            CHECK(f.set_real(c, &vr, 1, &v));
        }
    }
    CHECK(f.exit_init(c));
    rows = (double *)calloc((size_t)steps * n_out, sizeof(double));
    half = steps / 2;
    if (run_steps(&f, c, step, 0, half, out, n_out, rows)) return 1;
    CHECK(f.get_state(c, &state));
    if (run_steps(&f, c, step, half, steps, out, n_out, rows)) return 1;
    for (i = 0; i < steps; ++i) {
        for (j = 0; j < n_out; ++j) {
            printf(j ? " %.17g" : "%.17g", rows[(size_t)i * n_out + j]);
        }
        printf("\n");
    }
    rc = replay(&f, c, state, step, half, steps, out, n_out, rows);
    if (rc == 0) printf("replay identical\n");
    CHECK(f.free_state(c, &state));
    CHECK(f.terminate(c));
    f.free_instance(c);
    printf("fmi %s\n", f.version());
    free(rows);
    lib_close(h);
    return rc;
}
