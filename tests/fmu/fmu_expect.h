/* EXPECT(call, want) for the sanitizer harnesses: counts calls that return the wrong status. */
#ifndef FMU_EXPECT_H
#define FMU_EXPECT_H
#include <stdio.h>

static int failures = 0;

#define EXPECT(call, want)                                                              \
    do {                                                                                \
        int got_ = (int)(call);                                                         \
        if (got_ != (want)) {                                                           \
            fprintf(stderr, "line %d: %s returned %d, want %d\n", __LINE__, #call, got_, \
                    (int)(want));                                                       \
            ++failures;                                                                 \
        }                                                                               \
    } while (0)

#endif
