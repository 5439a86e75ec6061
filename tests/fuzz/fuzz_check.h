/* What a harness asserts about the code under test, beyond "no crash, no sanitizer
 * report": a broken property aborts, which libFuzzer reports as a crash with the input
 * saved as an artefact. */
#ifndef SIXPOLE_FUZZ_CHECK_H
#define SIXPOLE_FUZZ_CHECK_H

#include <stdio.h>
#include <stdlib.h>

#define FUZZ_REQUIRE(cond, what)                                                         \
    do {                                                                                 \
        if (!(cond)) {                                                                   \
            fprintf(stderr, "%s:%d: property violated: %s (%s)\n", __FILE__, __LINE__,   \
                    (what), #cond);                                                      \
            abort();                                                                     \
        }                                                                                \
    } while (0)

#endif
