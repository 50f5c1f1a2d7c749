/* A minimal FMI 3.0 co-simulation master in C, the FMI 3.0 twin of fmi2_driver.c: the same
 * library loading (LoadLibrary under wine, dlopen natively or under qemu-user), the same run,
 * state replay and output format, so the platforms' digits compare line by line.
 *
 *   fmi3_driver LIB TOKEN STEP N_STEPS OUTS [VR=VALUE | bVR=0|1 ...]
 *
 * OUTS is a comma-separated list of Float64 references, each VR:N for an array of N values.
 * VR=VALUE sets a scalar Float64 (bVR= a Boolean) before fmi3ExitInitializationMode. */
#include "fmi3FunctionTypes.h"
#include "driver_common.h"

#define FMI3_DRIVER_FUNCTIONS(X)                                                           \
    X(InstantiateCoSimulation) X(FreeInstance) X(EnterInitializationMode)                 \
    X(ExitInitializationMode) X(SetFloat64) X(SetBoolean) X(GetFloat64) X(DoStep)        \
    X(Terminate) X(GetFMUState) X(SetFMUState) X(FreeFMUState) X(SerializedFMUStateSize) \
    X(SerializeFMUState) X(DeserializeFMUState) X(GetVersion)

typedef struct {
#define FMI3_DRIVER_FIELD(name) fmi3##name##TYPE *name;
    FMI3_DRIVER_FUNCTIONS(FMI3_DRIVER_FIELD)
} api;

static int load(lib_handle h, api *f) {
#define FMI3_DRIVER_LOAD(name) DRIVER_LOAD(f, h, "fmi3", fmi3, name)
    FMI3_DRIVER_FUNCTIONS(FMI3_DRIVER_LOAD)
    return 1;
}

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message) {
    (void)env;
    fprintf(stderr, "[%d %s] %s\n", (int)status, category ? category : "", message);
}

typedef struct {
    fmi3ValueReference vr[MAX_OUT];
    size_t nvr, n_values;
} outs;

static int parse_outs(const char *text, outs *o) {
    const char *p = text;
    o->nvr = o->n_values = 0;
    while (*p && o->nvr < MAX_OUT) {
        o->vr[o->nvr++] = (fmi3ValueReference)strtoul(p, (char **)&p, 10);
        o->n_values += *p == ':' ? strtoul(p + 1, (char **)&p, 10) : 1;
        if (*p == ',') ++p;
    }
    return o->nvr > 0;
}

static int run_steps(const api *f, fmi3Instance c, double h, int first, int last, const outs *o,
                     double *rows) {
    fmi3Boolean event, terminate, early;
    fmi3Float64 reached;
    int k;
    for (k = first; k < last; ++k) {
        CHECK(f->DoStep(c, k * h, h, fmi3True, &event, &terminate, &early, &reached));
        CHECK(f->GetFloat64(c, o->vr, o->nvr, rows + (size_t)k * o->n_values, o->n_values));
    }
    return 0;
}

static int replay(const api *f, fmi3Instance c, fmi3FMUState state, double h, int half,
                  int steps, const outs *o, const double *rows) {
    size_t size = 0, n = (size_t)steps * o->n_values, from = (size_t)half * o->n_values;
    double *again = (double *)calloc(n, sizeof(double));
    fmi3Byte *bytes;
    fmi3FMUState copy = NULL;
    int pass, same = 1;
    CHECK(f->SerializedFMUStateSize(c, state, &size));
    bytes = (fmi3Byte *)malloc(size);
    CHECK(f->SerializeFMUState(c, state, bytes, size));
    CHECK(f->DeserializeFMUState(c, bytes, size, &copy));
    for (pass = 0; pass < 2; ++pass) {
        CHECK(f->SetFMUState(c, pass == 0 ? state : copy));
        if (run_steps(f, c, h, half, steps, o, again)) return 1;
        same = same && memcmp(again + from, rows + from, sizeof(double) * (n - from)) == 0;
    }
    CHECK(f->FreeFMUState(c, &copy));
    free(bytes);
    free(again);
    return same ? 0 : 3;
}

static int apply(const api *f, fmi3Instance c, const char *set) {
    int boolean = set[0] == 'b';
    fmi3ValueReference vr = (fmi3ValueReference)strtoul(set + boolean, NULL, 10);
    const char *eq = strchr(set, '=');
    fmi3Float64 v = eq ? strtod(eq + 1, NULL) : 0.0;
    fmi3Boolean b = v != 0.0;
    if (eq == NULL) return 2;
    CHECK(boolean ? f->SetBoolean(c, &vr, 1, &b, 1) : f->SetFloat64(c, &vr, 1, &v, 1));
    return 0;
}

int main(int argc, char **argv) {
    api f;
    outs o;
    lib_handle h;
    fmi3Instance c;
    fmi3FMUState state = NULL;
    double step, *rows;
    int steps, half, i, rc;
    if (argc < 6) {
        fprintf(stderr, "usage: %s LIB TOKEN STEP N_STEPS OUTS [VR=VALUE ...]\n", argv[0]);
        return 2;
    }
    step = strtod(argv[3], NULL);
    steps = atoi(argv[4]);
    if (steps < 2 || steps > MAX_STEPS || !parse_outs(argv[5], &o)) return 2;
    h = lib_open(argv[1]);
    if (h == NULL || !load(h, &f)) {
        fprintf(stderr, "cannot load %s\n", argv[1]);
        return 1;
    }
    c = f.InstantiateCoSimulation("driver", argv[2], NULL, fmi3False, fmi3False, fmi3False,
                                  fmi3False, NULL, 0, NULL, logger, NULL);
    if (c == NULL) return 1;
    CHECK(f.EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0));
    for (i = 6; i < argc; ++i) {
        if (apply(&f, c, argv[i])) return 1;
    }
    CHECK(f.ExitInitializationMode(c));
    rows = (double *)calloc((size_t)steps * o.n_values, sizeof(double));
    half = steps / 2;
    if (run_steps(&f, c, step, 0, half, &o, rows)) return 1;
    CHECK(f.GetFMUState(c, &state));
    if (run_steps(&f, c, step, half, steps, &o, rows)) return 1;
    print_rows("", rows, steps, o.n_values);
    rc = replay(&f, c, state, step, half, steps, &o, rows);
    if (rc == 0) printf("replay identical\n");
    CHECK(f.FreeFMUState(c, &state));
    CHECK(f.Terminate(c));
    f.FreeInstance(c);
    printf("fmi %s\n", f.GetVersion());
    free(rows);
    return rc;
}
