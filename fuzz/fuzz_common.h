/* fuzz_common.h - what the libFuzzer harnesses in fuzz/ share (docs/fuzzing.md).
 *
 * FUZZ_CHECK(cond, ...) states a property of the code under test: when it
 * does not hold, the harness prints one line and aborts, so libFuzzer saves
 * the input as a crash like any sanitizer report. */
#ifndef FUZZ_COMMON_H
#define FUZZ_COMMON_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FUZZ_CHECK(cond, ...)                                                                      \
    do {                                                                                           \
        if (!(cond)) {                                                                             \
            fprintf(stderr, "%s:%d: property violated: %s: ", __FILE__, __LINE__, #cond);          \
            fprintf(stderr, __VA_ARGS__);                                                          \
            fputc('\n', stderr);                                                                   \
            abort();                                                                               \
        }                                                                                          \
    } while (0)

/* A message the project wrote for the user: non-empty, one line, NUL
 * terminated inside its buffer, starting with prefix (NULL: any). */
static inline void fuzz_check_message(const char *err, size_t cap, const char *prefix)
{
    FUZZ_CHECK(memchr(err, '\0', cap) != NULL, "message not terminated");
    FUZZ_CHECK(err[0] != '\0', "empty message");
    FUZZ_CHECK(strchr(err, '\n') == NULL && strchr(err, '\r') == NULL,
               "message is not one line: \"%s\"", err);
    if (prefix)
        FUZZ_CHECK(strncmp(err, prefix, strlen(prefix)) == 0,
                   "message \"%s\" does not start with \"%s\"", err, prefix);
}

/* A file holding exactly data[0..len), for parsers that only take a path:
 * one memfd per process (memfd_create, nothing on disk), rewritten on each
 * call and reached as /proc/self/fd/N. Returns that path (static). */
const char *fuzz_memfile(const uint8_t *data, size_t len);

#endif
