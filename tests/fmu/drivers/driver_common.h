/* What fmi2_driver.c and fmi3_driver.c share: loading a library on Windows (LoadLibrary, run
 * under wine) and elsewhere (dlopen, natively or under qemu-user), the status check, the
 * printed rows ("%.17g", one line per step). */
#ifndef DRIVER_COMMON_H
#define DRIVER_COMMON_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_OUT 256
#define MAX_STEPS 100000

#ifdef DRIVER_NO_LOADER
/* a statically linked master fills its function table itself */
#elif defined(_WIN32)
#include <windows.h>
typedef HMODULE lib_handle;
static lib_handle lib_open(const char *path) { return LoadLibraryA(path); }
static void *lib_sym(lib_handle h, const char *name) { return (void *)GetProcAddress(h, name); }
#else
#include <dlfcn.h>
typedef void *lib_handle;
static lib_handle lib_open(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *lib_sym(lib_handle h, const char *name) { return dlsym(h, name); }
#endif

/* Fill table->name with the library's `prefix name` for every X(name) of a function list. */
#define DRIVER_LOAD(table, h, prefix, type_prefix, name)                            \
    (table)->name = (type_prefix##name##TYPE *)lib_sym(h, prefix #name);            \
    if ((table)->name == NULL) {                                                    \
        fprintf(stderr, "missing symbol %s%s\n", prefix, #name);                    \
        return 0;                                                                   \
    }

/* Return 1 from the calling function (the reason on stderr) unless `call` returns OK (0). */
#define CHECK(call)                                                                 \
    do {                                                                            \
        int st_ = (int)(call);                                                      \
        if (st_ != 0) {                                                             \
            fprintf(stderr, "line %d: %s returned %d\n", __LINE__, #call, st_);     \
            return 1;                                                               \
        }                                                                           \
    } while (0)

static void print_rows(const char *tag, const double *rows, int steps, size_t n) {
    int i;
    size_t j;
    for (i = 0; i < steps; ++i) {
        fputs(tag, stdout);
        for (j = 0; j < n; ++j) printf(j ? " %.17g" : "%.17g", rows[(size_t)i * n + j]);
        printf("\n");
    }
}

#endif
