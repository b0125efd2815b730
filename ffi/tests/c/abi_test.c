/*
 * Tests of the C ABI from C: every kind of bad input gives a status and a message, never
 * a crash; snapshots, caller memory, threads and the 1D meter work. tests/run-all.sh
 * builds it (C99, -Wall -Wextra -Werror -pedantic), links it statically and runs it under
 * valgrind memcheck. It ends with the line "N passed, N failed".
 */
#define _POSIX_C_SOURCE 200112L /* posix_memalign, in strict C99 */
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "shaketray.h"

static int passed = 0, failed = 0;

#define CHECK(cond)                                                                   \
    do {                                                                              \
        if (cond) {                                                                   \
            passed++;                                                                 \
        } else {                                                                      \
            failed++;                                                                 \
            fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond);  \
        }                                                                             \
    } while (0)

#define EXPECT(call, status)                                                          \
    do {                                                                              \
        shaketray_status got_ = (call);                                               \
        if (got_ == (status)) {                                                       \
            passed++;                                                                 \
        } else {                                                                      \
            failed++;                                                                 \
            fprintf(stderr, "%s:%d: %s gave %s, expected %s\n", __FILE__, __LINE__,   \
                    #call, shaketray_status_name(got_), shaketray_status_name(status)); \
        }                                                                             \
    } while (0)

#define OK(call) EXPECT(call, SHAKETRAY_STATUS_OK)

static const char *message(const shaketray_system *sys) {
    static char buf[512];
    buf[0] = '\0';
    shaketray_last_error(sys, buf, sizeof buf, NULL);
    return buf;
}

static int contains(const char *text, const char *part) { return strstr(text, part) != NULL; }

static shaketray_params defaults(uint32_t dimension) {
    shaketray_params p = {.size = sizeof p};
    shaketray_params_default(dimension, &p);
    return p;
}

static shaketray_info info_of(const shaketray_system *sys) {
    shaketray_info info = {.size = sizeof info};
    OK(shaketray_get_info(sys, &info));
    return info;
}

/* The one way to a system with a state: shaketray_new, then a shaketray_set_* call. */
static shaketray_system *with_area_fractions(const shaketray_params *p, double rl, double rs,
                                             uint64_t seed) {
    shaketray_system *sys = NULL;
    size_t nl = 0, ns = 0;
    OK(shaketray_counts_for_area_fractions(p, rl, rs, &nl, &ns));
    OK(shaketray_new(p, nl + ns, &sys));
    OK(shaketray_set_area_fractions(sys, rl, rs, seed));
    return sys;
}

static shaketray_system *with_block(const shaketray_params *p, size_t nl, size_t ns) {
    shaketray_system *sys = NULL;
    OK(shaketray_new(p, nl + ns, &sys));
    OK(shaketray_set_block(sys, nl, ns));
    return sys;
}

static shaketray_system *with_explicit(const shaketray_params *p, size_t n, const uint8_t *species,
                                       const double *x, const double *v, uint64_t step) {
    shaketray_system *sys = NULL;
    OK(shaketray_new(p, n, &sys));
    OK(shaketray_set_explicit(sys, n, species, x, v, step));
    return sys;
}

static shaketray_system *small_2d(uint64_t seed) {
    shaketray_params p = defaults(2);
    return with_area_fractions(&p, 0.05, 0.05, seed);
}

static uint64_t hash_of(const shaketray_system *sys) {
    uint64_t h = 0;
    OK(shaketray_state_hash(sys, &h));
    return h;
}

static void test_version_and_statuses(void) {
    int code;
    CHECK(strlen(shaketray_version()) > 0);
    for (code = 0; code <= SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE; code++) {
        CHECK(strncmp(shaketray_status_name(code), "SHAKETRAY_STATUS_", 17) == 0);
        CHECK(strlen(shaketray_status_message(code)) > 0);
    }
    CHECK(strcmp(shaketray_status_message(-1), "unknown status code") == 0);
    CHECK(strcmp(shaketray_status_name(99), "SHAKETRAY_STATUS_UNKNOWN") == 0);
}

static void test_params(void) {
    shaketray_params p = defaults(2);
    shaketray_system *sys = NULL;
    size_t nl = 0, ns = 0;

    CHECK(p.dimension == 2 && p.box_size == 40.0 && p.dt == 1e-4);
    CHECK(p.species[SHAKETRAY_SPECIES_SMALL].diameter == 0.5);
    CHECK(p.meter_start == 100.0 && p.meter_end == 200.0);
    OK(shaketray_params_validate(&p));
    OK(shaketray_counts_for_area_fractions(&p, 0.30, 0.25, &nl, &ns));
    CHECK(nl == 611 && ns == 2037);
    EXPECT(shaketray_params_default(3, &p), SHAKETRAY_STATUS_INVALID_ARGUMENT);
    CHECK(contains(message(NULL), "dimension = 3"));

    p = defaults(2);
    p.species[SHAKETRAY_SPECIES_SMALL].mass = -2.0;
    EXPECT(shaketray_new(&p, 3000, &sys), SHAKETRAY_STATUS_INVALID_PARAMS);
    CHECK(sys == NULL);
    CHECK(strcmp(message(NULL), "mass m_S = -2 must be positive (> 0)") == 0);

    p = defaults(2);
    p.restitution[1][0] = 0.3;
    EXPECT(shaketray_params_validate(&p), SHAKETRAY_STATUS_INVALID_PARAMS);
    CHECK(contains(message(NULL), "symmetric"));

    memset(&p, 0, sizeof p); /* size not set */
    EXPECT(shaketray_new(&p, 10, &sys), SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE);
    CHECK(contains(message(NULL), "sizeof(shaketray_params)"));

    p = defaults(1);
    EXPECT(shaketray_counts_for_area_fractions(&p, 0.3, 0.2, &nl, &ns),
           SHAKETRAY_STATUS_WRONG_DIMENSION);
    p = defaults(2);
    EXPECT(shaketray_counts_for_area_fractions(&p, 0.6, 0.6, &nl, &ns),
           SHAKETRAY_STATUS_INVALID_ARGUMENT);
    CHECK(contains(message(NULL), "rho_L + rho_S = 0.6 + 0.6 = 1.2"));
    p.dt = 0.01;
    EXPECT(shaketray_params_validate(&p), SHAKETRAY_STATUS_INVALID_PARAMS);
    CHECK(contains(message(NULL), "dt = 0.01"));
}

static void test_null_pointers(void) {
    shaketray_params p = defaults(2);
    shaketray_system *sys = small_2d(2);
    shaketray_system *none = NULL;
    size_t n = 0;
    uint8_t codes[4] = {0};
    double pos[8] = {0};
    shaketray_info info = {.size = sizeof info};
    shaketray_counters counters = {.size = sizeof counters};
    shaketray_profile profile = {.size = sizeof profile};

    EXPECT(shaketray_params_default(2, NULL), SHAKETRAY_STATUS_NULL_POINTER);
    EXPECT(shaketray_params_validate(NULL), SHAKETRAY_STATUS_NULL_POINTER);
    EXPECT(shaketray_counts_for_area_fractions(NULL, 0.1, 0.1, &n, &n), SHAKETRAY_STATUS_NULL_POINTER);
    EXPECT(shaketray_system_size(2, 10, NULL, &n), SHAKETRAY_STATUS_NULL_POINTER);
    EXPECT(shaketray_new(NULL, 10, &none), SHAKETRAY_STATUS_NULL_POINTER);
    EXPECT(shaketray_new(&p, 10, NULL), SHAKETRAY_STATUS_NULL_POINTER);
    CHECK(none == NULL);
    EXPECT(shaketray_init_in(NULL, 100, &p, 10, &none), SHAKETRAY_STATUS_NULL_POINTER);

    EXPECT(shaketray_step(NULL, 1), SHAKETRAY_STATUS_NULL_POINTER);
    CHECK(strcmp(message(NULL), "sys is NULL") == 0);
    EXPECT(shaketray_get_info(NULL, &info), SHAKETRAY_STATUS_NULL_POINTER);
    EXPECT(shaketray_get_info(sys, NULL), SHAKETRAY_STATUS_NULL_POINTER);
    CHECK(strcmp(message(sys), "out is NULL") == 0);
    EXPECT(shaketray_get_params(sys, NULL), SHAKETRAY_STATUS_NULL_POINTER);
    EXPECT(shaketray_get_counters(sys, NULL), SHAKETRAY_STATUS_NULL_POINTER);
    EXPECT(shaketray_get_counters(NULL, &counters), SHAKETRAY_STATUS_NULL_POINTER);
    EXPECT(shaketray_get_profile(sys, NULL), SHAKETRAY_STATUS_NULL_POINTER);
    EXPECT(shaketray_get_profile(NULL, &profile), SHAKETRAY_STATUS_NULL_POINTER);
    EXPECT(shaketray_state_hash(sys, NULL), SHAKETRAY_STATUS_NULL_POINTER);
    EXPECT(shaketray_order_parameter(sys, 40, NULL), SHAKETRAY_STATUS_NULL_POINTER);
    EXPECT(shaketray_large_spacing(sys, NULL), SHAKETRAY_STATUS_NULL_POINTER);
    EXPECT(shaketray_mean_large_spacing(sys, NULL), SHAKETRAY_STATUS_NULL_POINTER);
    EXPECT(shaketray_msd(sys, NULL), SHAKETRAY_STATUS_NULL_POINTER);
    EXPECT(shaketray_copy_positions(sys, NULL, 4, NULL), SHAKETRAY_STATUS_NULL_POINTER);
    EXPECT(shaketray_copy_velocities(sys, NULL, 4, NULL), SHAKETRAY_STATUS_NULL_POINTER);
    EXPECT(shaketray_copy_species(sys, NULL, 4, NULL), SHAKETRAY_STATUS_NULL_POINTER);
    EXPECT(shaketray_snapshot_write(sys, NULL, 4, NULL), SHAKETRAY_STATUS_NULL_POINTER);
    EXPECT(shaketray_snapshot_restore(sys, NULL, 4), SHAKETRAY_STATUS_NULL_POINTER);
    EXPECT(shaketray_meter_write(NULL, NULL, 0, &n), SHAKETRAY_STATUS_NULL_POINTER);
    EXPECT(shaketray_meter_restore(NULL, NULL, 0), SHAKETRAY_STATUS_NULL_POINTER);
    EXPECT(shaketray_set_explicit(sys, 2, codes, NULL, pos, 0), SHAKETRAY_STATUS_NULL_POINTER);
    EXPECT(shaketray_last_error(sys, NULL, 4, NULL), SHAKETRAY_STATUS_NULL_POINTER);
    OK(shaketray_free(NULL));
    /* Still intact after all that. */
    info = info_of(sys);
    CHECK(info.dimension == 2 && info.ready);
    OK(shaketray_free(sys));
}

static void test_buffers(void) {
    shaketray_system *sys = small_2d(3);
    size_t n = 0, needed = 0, size = 0, full = 0;
    double *pos;
    uint8_t *codes;
    uint8_t small[16];
    char tiny[8];

    n = (size_t)info_of(sys).particles;
    CHECK(n == 102 + 407);
    OK(shaketray_copy_positions(sys, NULL, 0, &needed));
    CHECK(needed == 2 * n);
    pos = (double *)malloc(needed * sizeof *pos);
    pos[0] = -1.0;
    EXPECT(shaketray_copy_positions(sys, pos, needed - 1, &needed), SHAKETRAY_STATUS_BUFFER_TOO_SMALL);
    CHECK(needed == 2 * n && pos[0] == -1.0);
    CHECK(contains(message(sys), "needed"));
    OK(shaketray_copy_positions(sys, pos, needed, NULL));
    CHECK(pos[0] >= 0.0 && pos[0] < 40.0);
    EXPECT(shaketray_copy_velocities(sys, pos, 3, NULL), SHAKETRAY_STATUS_BUFFER_TOO_SMALL);
    OK(shaketray_copy_velocities(sys, pos, needed, NULL));
    CHECK(pos[0] == 0.0); /* the random state starts at rest */
    free(pos);

    codes = (uint8_t *)malloc(n);
    EXPECT(shaketray_copy_species(sys, codes, n - 1, &needed), SHAKETRAY_STATUS_BUFFER_TOO_SMALL);
    CHECK(needed == n);
    OK(shaketray_copy_species(sys, codes, n, NULL));
    {
        size_t i, large = 0;
        for (i = 0; i < n; i++) {
            large += codes[i] == SHAKETRAY_SPECIES_LARGE;
            CHECK(codes[i] <= SHAKETRAY_SPECIES_SMALL);
        }
        CHECK(large == 102);
    }
    free(codes);

    EXPECT(shaketray_snapshot_write(sys, small, sizeof small, &size), SHAKETRAY_STATUS_BUFFER_TOO_SMALL);
    CHECK(size == 176 + 49 * n);

    /* The message buffer: cut and NUL-terminated, the full length told. */
    EXPECT(shaketray_last_error(sys, tiny, sizeof tiny, &full), SHAKETRAY_STATUS_BUFFER_TOO_SMALL);
    CHECK(tiny[7] == '\0' && strlen(tiny) == 7 && full > 7);
    OK(shaketray_last_error(sys, NULL, 0, &full));
    OK(shaketray_free(sys));
}

static void test_capacity_dimension_readiness(void) {
    shaketray_params p2 = defaults(2), p1 = defaults(1);
    shaketray_system *sys = NULL, *line = NULL;
    size_t size = 0, align = 0;
    double x = 0.0;

    EXPECT(shaketray_new(&p2, SHAKETRAY_MAX_PARTICLES + 1, &sys), SHAKETRAY_STATUS_CAPACITY_EXCEEDED);
    CHECK(sys == NULL && contains(message(NULL), "262144"));
    EXPECT(shaketray_system_size(2, (size_t)-1, &size, &align), SHAKETRAY_STATUS_CAPACITY_EXCEEDED);
    EXPECT(shaketray_system_size(4, 10, &size, &align), SHAKETRAY_STATUS_INVALID_ARGUMENT);

    OK(shaketray_new(&p2, 50, &sys));
    CHECK(info_of(sys).capacity == 8192);
    EXPECT(shaketray_set_random(sys, (size_t)-1, 2, 1), SHAKETRAY_STATUS_CAPACITY_EXCEEDED);
    EXPECT(shaketray_step(sys, 1), SHAKETRAY_STATUS_NOT_READY);
    EXPECT(shaketray_set_random(sys, 9000, 0, 1), SHAKETRAY_STATUS_CAPACITY_EXCEEDED);
    CHECK(contains(message(sys), "capacity is 8192"));
    EXPECT(shaketray_set_block(sys, 4, 4), SHAKETRAY_STATUS_WRONG_DIMENSION);
    EXPECT(shaketray_set_area_fractions(sys, 0.5, 0.45, 1), SHAKETRAY_STATUS_INVALID_ARGUMENT);
    OK(shaketray_set_random(sys, 10, 20, 1));
    EXPECT(shaketray_order_parameter(sys, 0, &x), SHAKETRAY_STATUS_INVALID_ARGUMENT);
    EXPECT(shaketray_order_parameter(sys, 100, &x), SHAKETRAY_STATUS_CAPACITY_EXCEEDED);
    OK(shaketray_order_parameter(sys, 40, &x));
    CHECK(x >= -1.0 && x <= 1.0);
    EXPECT(shaketray_mean_large_spacing(sys, &x), SHAKETRAY_STATUS_WRONG_DIMENSION);
    CHECK(info_of(sys).meter_samples == 0);
    EXPECT(shaketray_large_spacing(sys, &x), SHAKETRAY_STATUS_WRONG_DIMENSION);
    OK(shaketray_free(sys));

    line = with_block(&p1, 8, 16);
    EXPECT(shaketray_order_parameter(line, 40, &x), SHAKETRAY_STATUS_WRONG_DIMENSION);
    EXPECT(shaketray_mean_large_spacing(line, &x), SHAKETRAY_STATUS_NO_VALUE);
    CHECK(contains(message(line), "has not started"));
    uint64_t before = 0, after = 0;
    OK(shaketray_state_hash(line, &before));
    EXPECT(shaketray_set_block(line, 30, 0), SHAKETRAY_STATUS_PLACEMENT_FAILED);
    /* Refused before anything was overwritten: the block state is still there. */
    OK(shaketray_state_hash(line, &after));
    CHECK(after == before);
    OK(shaketray_step(line, 1));
    OK(shaketray_free(line));
}

static void test_simulation_failure(void) {
    shaketray_params p = defaults(2);
    shaketray_system *sys = NULL;
    uint8_t species[2] = {SHAKETRAY_SPECIES_LARGE, SHAKETRAY_SPECIES_SMALL};
    double pos[4] = {5.0, 5.0, 20.0, 20.0};
    double vel[4] = {1.0e6, 0.0, 0.0, 0.0}; /* 100 cm per step: a runaway */
    double out[4];

    sys = with_explicit(&p, 2, species, pos, vel, 7);
    EXPECT(shaketray_step(sys, 10), SHAKETRAY_STATUS_SIMULATION_FAILED);
    CHECK(contains(message(sys), "step 8"));
    EXPECT(shaketray_step(sys, 1), SHAKETRAY_STATUS_NOT_READY);
    CHECK(!info_of(sys).ready);
    OK(shaketray_copy_positions(sys, out, 4, NULL)); /* the failed state can be inspected */
    pos[0] = HUGE_VAL; /* not finite */
    EXPECT(shaketray_set_explicit(sys, 2, species, pos, vel, 0), SHAKETRAY_STATUS_INVALID_ARGUMENT);
    CHECK(contains(message(sys), "not finite"));
    OK(shaketray_free(sys));
}

static void test_bad_handles_and_caller_memory(void) {
    shaketray_params p = defaults(2);
    shaketray_system *sys = NULL, *ref = small_2d(4);
    size_t size = 0, align = 0;
    void *memory;
    uint64_t junk[64];
    uint64_t h = 0;

    memset(junk, 0, sizeof junk);
    EXPECT(shaketray_step((shaketray_system *)junk, 1), SHAKETRAY_STATUS_BAD_HANDLE);
    EXPECT(shaketray_free((shaketray_system *)junk), SHAKETRAY_STATUS_BAD_HANDLE);
    EXPECT(shaketray_state_hash((shaketray_system *)((char *)junk + 1), &h), SHAKETRAY_STATUS_BAD_HANDLE);

    OK(shaketray_system_size(2, 600, &size, &align));
    CHECK(size > 800000 && align >= 8);
    CHECK(posix_memalign(&memory, align, size) == 0);
    memset(memory, 0xab, size); /* the library zeroes what it needs */
    EXPECT(shaketray_init_in(memory, size - 1, &p, 600, &sys), SHAKETRAY_STATUS_BUFFER_TOO_SMALL);
    EXPECT(shaketray_init_in((char *)memory + 4, size, &p, 600, &sys), SHAKETRAY_STATUS_INVALID_ARGUMENT);
    EXPECT(shaketray_init_in(memory, size, &p, 9000, &sys), SHAKETRAY_STATUS_BUFFER_TOO_SMALL);
    CHECK(sys == NULL);
    OK(shaketray_init_in(memory, size, &p, 600, &sys));
    CHECK((void *)sys == memory);
    OK(shaketray_set_area_fractions(sys, 0.05, 0.05, 4));
    OK(shaketray_step(sys, 100));
    OK(shaketray_step(ref, 100));
    CHECK(hash_of(sys) == hash_of(ref));
    OK(shaketray_free(sys));
    /* The stale handle still lies in our memory: it is recognised, not used. */
    EXPECT(shaketray_step(sys, 1), SHAKETRAY_STATUS_BAD_HANDLE);
    CHECK(contains(message(NULL), "shaketray_free"));
    EXPECT(shaketray_free(sys), SHAKETRAY_STATUS_BAD_HANDLE);
    free(memory);
    OK(shaketray_free(ref));
}

static uint8_t *snapshot_of(shaketray_system *sys, size_t *size) {
    uint8_t *buf;
    OK(shaketray_snapshot_write(sys, NULL, 0, size));
    buf = (uint8_t *)malloc(*size);
    OK(shaketray_snapshot_write(sys, buf, *size, NULL));
    return buf;
}

static void test_snapshots(void) {
    shaketray_params p1 = defaults(1);
    shaketray_system *straight = small_2d(5), *split = small_2d(5), *other = small_2d(6), *line = NULL;
    size_t size = 0, line_size = 0;
    uint8_t *snap, *bad, *line_snap;
    uint64_t before;

    OK(shaketray_step(split, 100));
    snap = snapshot_of(split, &size);
    bad = (uint8_t *)malloc(size);
    before = hash_of(other);

    EXPECT(shaketray_snapshot_restore(other, snap, size - 1), SHAKETRAY_STATUS_SNAPSHOT_TRUNCATED);
    EXPECT(shaketray_snapshot_restore(other, snap, 3), SHAKETRAY_STATUS_SNAPSHOT_TRUNCATED);
    EXPECT(shaketray_snapshot_restore(other, NULL, 0), SHAKETRAY_STATUS_SNAPSHOT_TRUNCATED);
    memcpy(bad, snap, size);
    bad[size / 2] ^= 0x10;
    EXPECT(shaketray_snapshot_restore(other, bad, size), SHAKETRAY_STATUS_SNAPSHOT_CORRUPT);
    CHECK(contains(message(other), "checksum"));
    memcpy(bad, snap, size);
    bad[0] = 'X';
    EXPECT(shaketray_snapshot_restore(other, bad, size), SHAKETRAY_STATUS_SNAPSHOT_CORRUPT);
    memcpy(bad, snap, size);
    bad[8] = 7; /* format version */
    EXPECT(shaketray_snapshot_restore(other, bad, size), SHAKETRAY_STATUS_SNAPSHOT_INCOMPATIBLE);
    line = with_block(&p1, 8, 16);
    line_snap = snapshot_of(line, &line_size);
    EXPECT(shaketray_snapshot_restore(other, line_snap, line_size), SHAKETRAY_STATUS_SNAPSHOT_INCOMPATIBLE);
    EXPECT(shaketray_snapshot_restore(line, snap, size), SHAKETRAY_STATUS_SNAPSHOT_INCOMPATIBLE);
    CHECK(hash_of(other) == before);

    OK(shaketray_snapshot_restore(other, snap, size));
    CHECK(hash_of(other) == hash_of(split));
    OK(shaketray_step(other, 100));
    OK(shaketray_step(straight, 200));
    CHECK(hash_of(other) == hash_of(straight));

    free(snap);
    free(bad);
    free(line_snap);
    OK(shaketray_free(straight));
    OK(shaketray_free(split));
    OK(shaketray_free(other));
    OK(shaketray_free(line));
}

static void test_explicit_state(void) {
    shaketray_params p = defaults(2);
    shaketray_system *sys = NULL;
    uint8_t species[3] = {0, 1, 1}, bad_species[3] = {0, 1, 5}, got_species[3];
    double pos[6] = {1.0, 1.0, 5.0, 5.0, -3.0, 41.5};
    double vel[6] = {0.5, 0.0, 0.0, -0.5, 1.0, 1.0};
    double got[6];

    sys = with_explicit(&p, 3, species, pos, vel, 42);
    CHECK(info_of(sys).step == 42);
    OK(shaketray_copy_positions(sys, got, 6, NULL));
    CHECK(got[0] == 1.0 && got[3] == 5.0 && got[4] > 36.99 && got[4] < 37.01 && got[5] > 1.49);
    OK(shaketray_copy_velocities(sys, got, 6, NULL));
    CHECK(memcmp(got, vel, sizeof vel) == 0);
    OK(shaketray_copy_species(sys, got_species, 3, NULL));
    CHECK(memcmp(got_species, species, 3) == 0);
    EXPECT(shaketray_set_explicit(sys, 3, bad_species, pos, vel, 0), SHAKETRAY_STATUS_INVALID_ARGUMENT);
    CHECK(contains(message(sys), "species[2] = 5"));
    EXPECT(shaketray_set_explicit(sys, 100000, species, pos, vel, 0), SHAKETRAY_STATUS_CAPACITY_EXCEEDED);
    OK(shaketray_set_explicit(sys, 0, NULL, NULL, NULL, 0));
    OK(shaketray_step(sys, 5));
    OK(shaketray_free(sys));
}

static void test_line_meter(void) {
    shaketray_params p = defaults(1);
    shaketray_system *line = NULL;
    double mean = 0.0, msd = -1.0, spacing = 0.0;

    p.meter_start = 0.002;
    p.meter_end = 0.005;
    line = with_block(&p, 8, 16);
    OK(shaketray_large_spacing(line, &spacing));
    CHECK(fabs(spacing - 1.0) < 1e-12); /* L centres one D_L apart */
    OK(shaketray_step(line, 100));
    CHECK(info_of(line).meter_samples == 31); /* steps 20..=50 */
    OK(shaketray_mean_large_spacing(line, &mean));
    OK(shaketray_msd(line, &msd));
    CHECK(mean > 0.9 && mean < 1.1 && msd >= 0.0);

    /* Stopped inside the window at step 35: the snapshot and the meter's saved state,
     * restored into a fresh handle, continue to the same bits. */
    {
        shaketray_system *part = NULL, *resumed = NULL;
        uint8_t *snap, *meter, *late;
        size_t snap_size = 0, meter_size = 0, late_size = 0;
        double mean2 = 0.0, msd2 = -1.0;
        part = with_block(&p, 8, 16);
        OK(shaketray_step(part, 35));
        snap = snapshot_of(part, &snap_size);
        OK(shaketray_meter_write(part, NULL, 0, &meter_size));
        CHECK(meter_size == 68 + 8 * 8);
        meter = malloc(meter_size);
        EXPECT(shaketray_meter_write(part, meter, meter_size - 1, NULL), SHAKETRAY_STATUS_BUFFER_TOO_SMALL);
        OK(shaketray_meter_write(part, meter, meter_size, NULL));
        OK(shaketray_step(part, 1));
        OK(shaketray_meter_write(part, NULL, 0, &late_size));
        late = malloc(late_size);
        OK(shaketray_meter_write(part, late, late_size, NULL));
        OK(shaketray_free(part));

        OK(shaketray_new(&p, 24, &resumed));
        OK(shaketray_snapshot_restore(resumed, snap, snap_size));
        EXPECT(shaketray_meter_restore(resumed, late, late_size), SHAKETRAY_STATUS_SNAPSHOT_INCOMPATIBLE);
        CHECK(contains(message(resumed), "another step"));
        EXPECT(shaketray_meter_restore(resumed, meter, meter_size - 1), SHAKETRAY_STATUS_SNAPSHOT_TRUNCATED);
        OK(shaketray_meter_restore(resumed, meter, meter_size));
        OK(shaketray_step(resumed, 65));
        OK(shaketray_mean_large_spacing(resumed, &mean2));
        OK(shaketray_msd(resumed, &msd2));
        CHECK(memcmp(&mean, &mean2, sizeof mean) == 0);
        CHECK(memcmp(&msd, &msd2, sizeof msd) == 0);
        OK(shaketray_free(resumed));
        free(snap);
        free(meter);
        free(late);
    }
    OK(shaketray_free(line));

    p.meter_end = 0.0001;
    EXPECT(shaketray_new(&p, 24, &line), SHAKETRAY_STATUS_INVALID_PARAMS);
    CHECK(contains(message(NULL), "averaging window [tau, T] = [0.002, 0.0001] s"));
}

struct job {
    uint64_t seed;
    uint64_t hash;
};

static void *run_job(void *arg) {
    struct job *job = (struct job *)arg;
    shaketray_params p = defaults(2);
    shaketray_system *sys = NULL;
    job->hash = 0;
    if (shaketray_new(&p, 200, &sys) == SHAKETRAY_STATUS_OK) {
        if (shaketray_set_area_fractions(sys, 0.03, 0.03, job->seed) == SHAKETRAY_STATUS_OK &&
            shaketray_step(sys, 50) == SHAKETRAY_STATUS_OK) {
            shaketray_state_hash(sys, &job->hash);
        }
        shaketray_free(sys);
    }
    return NULL;
}

static void test_threads(void) {
    struct job alone[2] = {{11, 0}, {12, 0}}, together[2] = {{11, 0}, {12, 0}};
    pthread_t threads[2];
    int i;
    for (i = 0; i < 2; i++) {
        run_job(&alone[i]);
    }
    for (i = 0; i < 2; i++) {
        CHECK(pthread_create(&threads[i], NULL, run_job, &together[i]) == 0);
    }
    for (i = 0; i < 2; i++) {
        pthread_join(threads[i], NULL);
        CHECK(together[i].hash != 0 && together[i].hash == alone[i].hash);
    }
    CHECK(alone[0].hash != alone[1].hash);
}

/* shaketray_params as an older header declared it: up to overlap_limit, without the two
 * placement fields that follow it in this version. */
typedef struct old_params {
    uint32_t size;
    uint32_t dimension;
    double box_size, dt, stiffness, amplitude, frequency;
    shaketray_species_params species[2];
    double restitution[2][2];
    double meter_start, meter_end, neighbour_skin, overlap_limit;
} old_params;

/* An old struct followed by bytes the library must not touch. */
typedef struct guarded_params {
    old_params old;
    unsigned char guard[64];
} guarded_params;

static int untouched(const unsigned char *guard, size_t n) {
    size_t i;
    for (i = 0; i < n; i++) {
        if (guard[i] != 0xa5) return 0;
    }
    return 1;
}

static void test_struct_sizes(void) {
    guarded_params g;
    shaketray_params now = {.size = sizeof now}, big;
    shaketray_system *sys = NULL;
    struct {
        shaketray_info info;
        unsigned char guard[64];
    } gi;
    struct {
        uint32_t size;
        uint64_t contacts;
        unsigned char guard[64];
    } old_counters;

    CHECK(sizeof(old_params) + 16 == sizeof(shaketray_params));
    memset(&g, 0xa5, sizeof g);
    g.old.size = sizeof g.old;
    /* An older program: the library writes and reads only the bytes it passes. */
    OK(shaketray_params_default(2, (shaketray_params *)&g.old));
    CHECK(untouched(g.guard, sizeof g.guard));
    CHECK(g.old.size == sizeof g.old && g.old.box_size == 40.0 && g.old.overlap_limit == 0.9);
    g.old.box_size = 30.0;
    OK(shaketray_new((const shaketray_params *)&g.old, 100, &sys));
    OK(shaketray_get_params(sys, &now));
    CHECK(now.size == sizeof now && now.box_size == 30.0);
    CHECK(now.placement_tolerance == 0.01 && now.placement_max_iterations == 100000);
    g.old.box_size = 0.0;
    OK(shaketray_get_params(sys, (shaketray_params *)&g.old));
    CHECK(g.old.box_size == 30.0 && untouched(g.guard, sizeof g.guard));
    OK(shaketray_set_area_fractions(sys, 0.1, 0.1, 1));
    OK(shaketray_step(sys, 10));
    memset(&old_counters, 0xa5, sizeof old_counters);
    old_counters.size = 16;
    OK(shaketray_get_counters(sys, (shaketray_counters *)&old_counters));
    CHECK(old_counters.size == 16 && old_counters.contacts < 1000);
    CHECK(untouched(old_counters.guard, sizeof old_counters.guard));

    /* A newer program (a larger struct), or a size never set: refused, nothing touched. */
    big = now;
    big.size = sizeof big + 8;
    EXPECT(shaketray_params_validate(&big), SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE);
    CHECK(contains(message(NULL), "newer shaketray.h"));
    EXPECT(shaketray_get_params(sys, &big), SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE);
    CHECK(big.size == sizeof big + 8 && big.box_size == 30.0);
    memset(&gi, 0xa5, sizeof gi);
    gi.info.size = 0;
    EXPECT(shaketray_get_info(sys, &gi.info), SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE);
    CHECK(contains(message(sys), "out->size = 0"));
    CHECK(untouched(gi.guard, sizeof gi.guard) && untouched((unsigned char *)&gi.info + 4, 8));
    gi.info.size = 12;
    EXPECT(shaketray_get_info(sys, &gi.info), SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE);
    gi.info.size = sizeof gi.info;
    OK(shaketray_get_info(sys, &gi.info));
    CHECK(gi.info.step == 10 && gi.info.particles == gi.info.large + gi.info.small);
    CHECK(untouched(gi.guard, sizeof gi.guard));
    OK(shaketray_free(sys));
}

static void test_profile_and_step_limit(void) {
    shaketray_params p = defaults(2);
    shaketray_system *sys = small_2d(9);
    shaketray_profile t = {.size = sizeof t};
    uint8_t species[1] = {SHAKETRAY_SPECIES_SMALL};
    double x[2] = {1.0, 1.0}, v[2] = {0.0, 0.0}, phi = 0.0;
    uint64_t before = 0;

    OK(shaketray_step(sys, 50));
    OK(shaketray_order_parameter(sys, 40, &phi));
    OK(shaketray_get_profile(sys, &t));
    CHECK(t.steps == 50 && t.order_parameter_calls == 1);
    CHECK(t.force_seconds > 0.0 && t.neighbour_seconds > 0.0 && t.integration_seconds > 0.0);
    CHECK(t.force_seconds + t.neighbour_seconds + t.integration_seconds <= t.step_seconds);
    CHECK(t.placement_seconds > 0.0 && t.meter_seconds == 0.0);
    OK(shaketray_free(sys));

    /* A step that would carry the step count past 2^64 - 1 is refused; nothing moves. */
    sys = with_explicit(&p, 1, species, x, v, UINT64_MAX - 1);
    before = hash_of(sys);
    EXPECT(shaketray_step(sys, 2), SHAKETRAY_STATUS_INVALID_ARGUMENT);
    CHECK(contains(message(sys), "largest step count"));
    CHECK(hash_of(sys) == before && info_of(sys).ready);
    OK(shaketray_step(sys, 1));
    CHECK(info_of(sys).step == UINT64_MAX);
    OK(shaketray_free(sys));
}

int main(void) {
    test_version_and_statuses();
    test_params();
    test_null_pointers();
    test_buffers();
    test_capacity_dimension_readiness();
    test_simulation_failure();
    test_bad_handles_and_caller_memory();
    test_snapshots();
    test_explicit_state();
    test_line_meter();
    test_threads();
    test_struct_sizes();
    test_profile_and_step_limit();
    printf("abi_test: %d passed, %d failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}
