/*
 * The C end of the cross-process, cross-language snapshot test (ffi/tests/snapshot_across.sh),
 * through the C ABI. Same arguments and output as ffi/examples/snapshot_across.rs:
 *
 *   across run    2d|1d STEPS        uninterrupted run from the initial state
 *   across write  2d|1d STEPS FILE   the same, then the snapshot into FILE
 *   across resume FILE STEPS         restore FILE in a fresh empty system, step on
 *
 * Each prints "hash = 0x..." (the state hash at the end). Initial states: 2D, the paper's
 * default case (0.30, 0.25), seed 1; 1D, the unmixed block of 8 L and 16 S.
 */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "shaketray.h"

static void die(const char *what, const char *detail) {
    fprintf(stderr, "across (C): %s: %s\n", what, detail);
    exit(1);
}

static void check(shaketray_status status, const shaketray_system *sys, const char *what) {
    char message[512];
    if (status == SHAKETRAY_STATUS_OK) {
        return;
    }
    shaketray_last_error(sys, message, sizeof message, NULL);
    fprintf(stderr, "across (C): %s: %s: %s\n", what, shaketray_status_name(status), message);
    exit(1);
}

static uint64_t steps_of(const char *arg) {
    char *end = NULL;
    unsigned long long v = strtoull(arg, &end, 10);
    if (*arg == '\0' || *end != '\0') {
        die("STEPS is not a number", arg);
    }
    return (uint64_t)v;
}

static shaketray_system *initial(const char *dim) {
    shaketray_params p = {.size = sizeof p};
    shaketray_system *sys = NULL;
    size_t nl = 0, ns = 0;
    if (strcmp(dim, "2d") == 0) {
        check(shaketray_params_default(2, &p), NULL, "params");
        check(shaketray_counts_for_area_fractions(&p, 0.30, 0.25, &nl, &ns), NULL, "counts");
        check(shaketray_new(&p, nl + ns, &sys), NULL, "new");
        check(shaketray_set_area_fractions(sys, 0.30, 0.25, 1), sys, "set_area_fractions");
    } else if (strcmp(dim, "1d") == 0) {
        check(shaketray_params_default(1, &p), NULL, "params");
        check(shaketray_new(&p, 8 + 16, &sys), NULL, "new");
        check(shaketray_set_block(sys, 8, 16), sys, "set_block");
    } else {
        die("give 2d or 1d, not", dim);
    }
    return sys;
}

static void write_file(const char *file, const uint8_t *bytes, size_t size) {
    FILE *f = fopen(file, "wb");
    if (f == NULL || fwrite(bytes, 1, size, f) != size || fclose(f) != 0) {
        die("cannot write", file);
    }
}

static uint8_t *read_file(const char *file, size_t *size) {
    FILE *f = fopen(file, "rb");
    uint8_t *bytes = NULL;
    long end;
    if (f == NULL || fseek(f, 0, SEEK_END) != 0 || (end = ftell(f)) < 0 ||
        fseek(f, 0, SEEK_SET) != 0) {
        die("cannot read", file);
    }
    bytes = malloc(end > 0 ? (size_t)end : 1);
    if (bytes == NULL || fread(bytes, 1, (size_t)end, f) != (size_t)end) {
        die("cannot read", file);
    }
    fclose(f);
    *size = (size_t)end;
    return bytes;
}

/* A little-endian integer of the snapshot header (kernel/src/snapshot.rs). */
static uint64_t header_le(const uint8_t *bytes, size_t at, size_t width) {
    uint64_t v = 0;
    size_t i;
    for (i = 0; i < width; i++) {
        v |= (uint64_t)bytes[at + i] << (8 * i);
    }
    return v;
}

static void finish(shaketray_system *sys, uint64_t steps, const char *file) {
    uint64_t hash = 0;
    check(shaketray_step(sys, steps), sys, "step");
    if (file != NULL) {
        size_t size = 0;
        uint8_t *bytes;
        check(shaketray_snapshot_write(sys, NULL, 0, &size), sys, "snapshot size");
        bytes = malloc(size);
        if (bytes == NULL) {
            die("out of memory", file);
        }
        check(shaketray_snapshot_write(sys, bytes, size, NULL), sys, "snapshot_write");
        write_file(file, bytes, size);
        free(bytes);
    }
    check(shaketray_state_hash(sys, &hash), sys, "hash");
    printf("hash = 0x%016" PRIx64 "\n", hash);
    check(shaketray_free(sys), NULL, "free");
}

int main(int argc, char **argv) {
    if (argc == 4 && strcmp(argv[1], "run") == 0) {
        finish(initial(argv[2]), steps_of(argv[3]), NULL);
    } else if (argc == 5 && strcmp(argv[1], "write") == 0) {
        finish(initial(argv[2]), steps_of(argv[3]), argv[4]);
    } else if (argc == 4 && strcmp(argv[1], "resume") == 0) {
        size_t size = 0;
        uint8_t *bytes = read_file(argv[2], &size);
        shaketray_params p = {.size = sizeof p};
        shaketray_system *sys = NULL;
        uint64_t dim, count;
        if (size < 32) {
            die("not a snapshot (too short)", argv[2]);
        }
        dim = header_le(bytes, 12, 4);
        count = header_le(bytes, 24, 8);
        if (dim != 1 && dim != 2) {
            die("not a 1D or 2D snapshot", argv[2]);
        }
        check(shaketray_params_default((uint32_t)dim, &p), NULL, "params");
        check(shaketray_new(&p, (size_t)count, &sys), NULL, "new");
        check(shaketray_snapshot_restore(sys, bytes, size), sys, "snapshot_restore");
        free(bytes);
        finish(sys, steps_of(argv[3]), NULL);
    } else {
        die("usage", "across run 2d|1d STEPS | write 2d|1d STEPS FILE | resume FILE STEPS");
    }
    return 0;
}
