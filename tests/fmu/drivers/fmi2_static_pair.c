/* Two manta FMUs linked statically into one program, each compiled from its sources/ with the
 * standard -DFMI2_FUNCTION_PREFIX=<id>_ (test_build_static_link.py builds it with
 * -DFMU_A=quad_ -DFMU_B=ball_). Steps both instances interleaved and prints each one's outputs
 * ("a " / "b " lines, "%.17g"), which must equal what each FMU's own shared library gives.
 *
 *   fmi2_static_pair N_STEPS  GUID_A STEP_A OUTS_A [SETS_A ...]  --  GUID_B STEP_B OUTS_B [...]
 */
#define FMI2_DRIVER_NO_MAIN
#include "fmi2_driver.c"

#define PASTE_(a, b) a##b
#define PASTE(a, b) PASTE_(a, b)

/* extern fmi2DoStepTYPE quad_fmi2DoStep; ... for both prefixes */
#define DECLARE_A(name) extern fmi2##name##TYPE PASTE(FMU_A, fmi2##name);
#define DECLARE_B(name) extern fmi2##name##TYPE PASTE(FMU_B, fmi2##name);
FMI2_DRIVER_FUNCTIONS(DECLARE_A)
FMI2_DRIVER_FUNCTIONS(DECLARE_B)

typedef struct {
    api f;
    fmi2Component c;
    double step;
    fmi2ValueReference out[MAX_OUT];
    size_t n_out;
    double *rows;
} fmu;

/* argv: GUID STEP OUTS [SETS...], up to "--" or the end; the number of arguments used. */
static int setup(fmu *m, int steps, int argc, char **argv) {
    int n = 0;
    while (n < argc && strcmp(argv[n], "--") != 0) ++n;
    if (n < 3) return -1;
    m->step = strtod(argv[1], NULL);
    m->n_out = parse_vrs(argv[2], m->out);
    m->c = start(&m->f, argv[0], argv + 3, n - 3);
    m->rows = (double *)calloc((size_t)steps * m->n_out, sizeof(double));
    return m->c == NULL ? -1 : n;
}

int main(int argc, char **argv) {
    fmu a, b;
    int steps, used, k;
    if (argc < 2) return 2;
    steps = atoi(argv[1]);
    if (steps < 1 || steps > MAX_STEPS) return 2;
#define FILL_A(name) a.f.name = PASTE(FMU_A, fmi2##name);
#define FILL_B(name) b.f.name = PASTE(FMU_B, fmi2##name);
    FMI2_DRIVER_FUNCTIONS(FILL_A)
    FMI2_DRIVER_FUNCTIONS(FILL_B)
    used = setup(&a, steps, argc - 2, argv + 2);
    if (used < 0 || 2 + used + 1 >= argc) return 1;
    if (setup(&b, steps, argc - 3 - used, argv + 3 + used) < 0) return 1;
    for (k = 0; k < steps; ++k) {
        if (run_steps(&a.f, a.c, a.step, k, k + 1, a.out, a.n_out, a.rows)) return 1;
        if (run_steps(&b.f, b.c, b.step, k, k + 1, b.out, b.n_out, b.rows)) return 1;
    }
    print_rows("a ", a.rows, steps, a.n_out);
    print_rows("b ", b.rows, steps, b.n_out);
    a.f.FreeInstance(a.c);
    b.f.FreeInstance(b.c);
    free(a.rows);
    free(b.rows);
    printf("fmi %s %s\n", a.f.GetVersion(), b.f.GetVersion());
    return 0;
}
