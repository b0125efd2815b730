/*
 * shaketray: binary granular mixtures on a horizontally oscillating tray (Fujii, Awazu and
 * Nishimori), as a C library: libshaketray.so / libshaketray.a.
 *
 * In short: create with shaketray_new (or shaketray_init_in), then give the system a state
 * with a shaketray_set_* call (or shaketray_snapshot_restore); every struct starts with a
 * uint32_t size that the caller sets to sizeof the struct, for output too
 * (shaketray_info info = {.size = sizeof info};); reads take a const handle, and those
 * that cannot fail come together in shaketray_get_info (shaketray_get_params, _counters
 * and _profile fill their own structs). The sections below say each in full.
 *
 * Conventions
 * -----------
 * Names: every function, type and constant starts with shaketray_ / SHAKETRAY_.
 *
 * Statuses: every function that can fail returns a shaketray_status; SHAKETRAY_STATUS_OK
 * (0) is success. shaketray_status_message() turns any status into a sentence, and
 * shaketray_last_error() gives the detailed message of the last failure (with the values
 * involved) on a handle, or on the calling thread for calls without one. No function
 * aborts or lets a Rust panic cross into the caller: every argument is checked and a bug
 * inside is caught and reported as SHAKETRAY_STATUS_PANIC. Outputs are written only on
 * success unless a function says otherwise.
 *
 * Units: CGS throughout (cm, g, s; velocities in cm/s, forces in dyn).
 *
 * Structs: every struct the library reads or writes (shaketray_params, shaketray_counters,
 * shaketray_info, shaketray_profile) starts with a uint32_t size, which the caller sets to
 * sizeof the struct before passing it, for output as for input:
 *     shaketray_params p = {.size = sizeof p};     (C99; in C++: p{}; p.size = sizeof p;)
 *     shaketray_info info = {.size = sizeof info};
 * The library reads and writes only the first size bytes. A struct only ever grows at its
 * end, so a program built against an older header passes a smaller size: the library
 * writes only the fields it knows of, and for the fields past size it reads uses the
 * defaults of shaketray_params_default. A size larger than the library's struct (a newer
 * header than the library), one that is not a multiple of 8 or below 8, or an unset size
 * is refused with SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE, and nothing is read or written.
 *
 * Creating a system: one way. Fill the parameters, create an empty system, set its state,
 * step, read, free:
 *     shaketray_params p = {.size = sizeof p};
 *     shaketray_params_default(2, &p);            // Table 1 of the paper; change fields
 *     size_t nl, ns;
 *     shaketray_counts_for_area_fractions(&p, 0.30, 0.25, &nl, &ns);
 *     shaketray_system *sys;
 *     shaketray_new(&p, nl + ns, &sys);           // or shaketray_init_in(memory, ...)
 *     shaketray_set_area_fractions(sys, 0.30, 0.25, 1);  // or set_random/block/explicit,
 *                                                 // or shaketray_snapshot_restore
 *     shaketray_step(sys, 10000);
 *     shaketray_info info = {.size = sizeof info};
 *     shaketray_get_info(sys, &info);             // step, time, particles, ...
 *     double phi;
 *     shaketray_order_parameter(sys, 40, &phi);
 *     shaketray_free(sys);
 * (each call returns a status; check it.)
 *
 * Reads take a const shaketray_system * and change no state (they may record a failure
 * message on the handle). The reads that cannot fail on a live handle (dimension,
 * capacity, particle counts, step, time, readiness, 1D meter samples) come together in
 * one struct, shaketray_info (shaketray_get_info); parameters, counters and the timing
 * profile in theirs (shaketray_get_params, shaketray_get_counters,
 * shaketray_get_profile). Every other read computes a value that may not exist (Phi, the
 * state hash, the L spacing, the 1D meter's averages) or fills a buffer, and, as every
 * call, returns a status with the value through an out pointer. No function returns a
 * value that could hide a failure.
 *
 * Ownership and memory: a shaketray_system is an opaque handle. shaketray_new() allocates
 * it (the only allocation the library makes) and shaketray_free() releases it;
 * shaketray_init_in() builds one in memory you provide (query its size and alignment
 * with shaketray_system_size()) and never allocates. Arrays the library reads are
 * copied; arrays it writes are yours, with their length in elements passed beside them.
 * A function that fills a buffer of variable size tells the size it needs when given a
 * NULL buffer and length 0, and refuses a buffer that is too small with
 * SHAKETRAY_STATUS_BUFFER_TOO_SMALL. Strings the library returns are static.
 *
 * Threads: a handle must not be used by two threads at the same time (not even to read
 * it: every call may record a message on it). Distinct handles share nothing and may be
 * used on different threads at once. Functions without a handle may be called from any
 * thread; their messages are kept per thread.
 *
 * Lifetime: using a handle after shaketray_free() is the caller's error; the library
 * detects it (SHAKETRAY_STATUS_BAD_HANDLE) only while the memory still holds the freed
 * handle, as for shaketray_init_in() memory.
 *
 * Determinism: the same version, parameters, seed (or explicit state) and step count give
 * the same state hash (shaketray_state_hash()) on every build and platform, equal to the
 * Rust kernel's.
 */

#ifndef SHAKETRAY_H
#define SHAKETRAY_H

/* Generated by cbindgen from ffi/src/lib.rs: do not edit. Regenerate with
 *     SHAKETRAY_BLESS=1 cargo test -p shaketray-ffi --test header */

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/**
 * Major version of the library this header belongs to; `shaketray_version()` gives the
 * version of the library loaded at run time ("MAJOR.MINOR.PATCH"). Within 0.x a new minor
 * version may change the ABI, so the SONAME is libshaketray.so.0.MINOR.
 */
#define SHAKETRAY_VERSION_MAJOR 0

/**
 * Minor version of the library this header belongs to.
 */
#define SHAKETRAY_VERSION_MINOR 1

/**
 * Patch version of the library this header belongs to.
 */
#define SHAKETRAY_VERSION_PATCH 0

/**
 * Largest number of particles a system can hold, in 1D and in 2D.
 */
#define SHAKETRAY_MAX_PARTICLES 262144

/**
 * Species code of a large, heavy particle (L) in species arrays and in `species[]`.
 */
#define SHAKETRAY_SPECIES_LARGE 0

/**
 * Species code of a small, light particle (S).
 */
#define SHAKETRAY_SPECIES_SMALL 1

/**
 * Status of a call. `SHAKETRAY_STATUS_OK` (0) is success; every other value says what
 * went wrong, `shaketray_status_message` turns it into a sentence and
 * `shaketray_last_error` gives the detailed message of the failure (with the values
 * involved, e.g. "mass m_S = -2 must be positive").
 */
enum shaketray_status
#if defined(__cplusplus) || __STDC_VERSION__ >= 202311L
  : int32_t
#endif // defined(__cplusplus) || __STDC_VERSION__ >= 202311L
 {
    /**
     * Success.
     */
    SHAKETRAY_STATUS_OK = 0,
    /**
     * A pointer argument that must not be NULL is NULL.
     */
    SHAKETRAY_STATUS_NULL_POINTER = 1,
    /**
     * An argument other than the params struct is invalid: a dimension other than 1 or
     * 2, an area fraction outside [0, 1), a species code other than 0 or 1, a non-finite
     * position or velocity, a misaligned pointer, M = 0, a step count past the largest
     * (2^64 - 1), ...
     */
    SHAKETRAY_STATUS_INVALID_ARGUMENT = 2,
    /**
     * A field of the params struct is invalid.
     */
    SHAKETRAY_STATUS_INVALID_PARAMS = 3,
    /**
     * The observable exists only in the other dimension (Phi is 2D; x_ave^L, the MSD
     * and the L spacing are 1D), or a snapshot of a 1D system was given to a 2D one.
     */
    SHAKETRAY_STATUS_WRONG_DIMENSION = 4,
    /**
     * More particles than the system (or any system: `SHAKETRAY_MAX_PARTICLES`) holds,
     * an M x M grid larger than the system's cell capacity, or more L particles than
     * the 1D meter holds.
     */
    SHAKETRAY_STATUS_CAPACITY_EXCEEDED = 5,
    /**
     * A caller buffer is smaller than needed (nothing was written to it, except by
     * `shaketray_last_error`, which writes what fits). The size needed was stored if the
     * call takes a size pointer.
     */
    SHAKETRAY_STATUS_BUFFER_TOO_SMALL = 6,
    /**
     * The random placement could not reach the density without overlaps, or the 1D
     * block state does not fit on the line.
     */
    SHAKETRAY_STATUS_PLACEMENT_FAILED = 7,
    /**
     * The system holds no state (none set yet, or setting it failed), or an earlier step
     * failed and the system stopped.
     */
    SHAKETRAY_STATUS_NOT_READY = 8,
    /**
     * A step failed (non-finite velocity, overlap past the limit, runaway move, pair
     * storage overflow); the system stops (then answers `SHAKETRAY_STATUS_NOT_READY` to
     * stepping) and its state is that of the failing step, for inspection.
     */
    SHAKETRAY_STATUS_SIMULATION_FAILED = 9,
    /**
     * The value is not defined yet or for this state: x_ave^L or the MSD before the
     * first step of the window [tau, T], or the L spacing with fewer than two L
     * particles or with L particles not numbered along the line.
     */
    SHAKETRAY_STATUS_NO_VALUE = 10,
    /**
     * A snapshot is shorter than its header says.
     */
    SHAKETRAY_STATUS_SNAPSHOT_TRUNCATED = 11,
    /**
     * A snapshot is damaged: bad magic, checksum mismatch, or contents that decode to an
     * invalid state.
     */
    SHAKETRAY_STATUS_SNAPSHOT_CORRUPT = 12,
    /**
     * A snapshot is intact but cannot be loaded here: another format version, the other
     * dimension, or more particles than this system's capacity.
     */
    SHAKETRAY_STATUS_SNAPSHOT_INCOMPATIBLE = 13,
    /**
     * `sys` does not point to a live handle (released by `shaketray_free`, never
     * created, or overwritten). Detection is best effort: using a freed allocated handle
     * is the caller's error.
     */
    SHAKETRAY_STATUS_BAD_HANDLE = 14,
    /**
     * The library could not allocate the system (`shaketray_new` only).
     */
    SHAKETRAY_STATUS_OUT_OF_MEMORY = 15,
    /**
     * A bug: a panic inside the library was caught at the boundary. The handle it
     * happened on refuses every later call except `shaketray_last_error` and
     * `shaketray_free`.
     */
    SHAKETRAY_STATUS_PANIC = 16,
    /**
     * A struct's `size` field is not one this library knows: not set (0, or garbage:
     * set it to `sizeof` the struct before the call), not a multiple of 8, or larger
     * than this library's struct (a program built against a newer header than the
     * library it runs with). Nothing was read or written.
     */
    SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE = 17,
};
#ifndef __cplusplus
#if __STDC_VERSION__ >= 202311L
typedef enum shaketray_status shaketray_status;
#else
typedef int32_t shaketray_status;
#endif // __STDC_VERSION__ >= 202311L
#endif // __cplusplus

/**
 * A simulated system: an opaque handle. Create it with `shaketray_new` (the library
 * allocates) or `shaketray_init_in` (in memory you provide), set its state with a
 * `shaketray_set_*` call or `shaketray_snapshot_restore`, release it with
 * `shaketray_free`. A handle must not be used by two threads at the same time; distinct
 * handles are independent and may be used on different threads at once.
 */
typedef struct shaketray_system shaketray_system;

/**
 * Properties of one species.
 */
typedef struct shaketray_species_params {
    /**
     * Mass m, g (> 0).
     */
    double mass;
    /**
     * Diameter D, cm (> 0).
     */
    double diameter;
    /**
     * Viscous tray friction mu, g/s (>= 0), Eq. 2 of the paper.
     */
    double tray_friction;
} shaketray_species_params;

/**
 * Every parameter of a system. Set `size` to `sizeof(shaketray_params)`, fill the rest
 * with `shaketray_params_default` and change the fields you need (see "Structs" above:
 * a library reads only the first `size` bytes, so a program built against an older,
 * shorter struct keeps working, with defaults for the fields it does not know).
 */
typedef struct shaketray_params {
    /**
     * `sizeof(shaketray_params)`, set by the caller before any call that takes the struct.
     */
    uint32_t size;
    /**
     * 1 (a ring of length W) or 2 (a W x W torus).
     */
    uint32_t dimension;
    /**
     * Box side W, cm (default 40 in 2D, 20 in 1D).
     */
    double box_size;
    /**
     * Time step dt, s (default 1e-4); must resolve the shortest contact with >= 10 steps.
     */
    double dt;
    /**
     * Elastic constant k, dyn/cm (default 1e4).
     */
    double stiffness;
    /**
     * Tray amplitude A, cm (default 10).
     */
    double amplitude;
    /**
     * Tray frequency nu, Hz (default 2).
     */
    double frequency;
    /**
     * `species[0]` is L (default m = 1 g, D = 1 cm, mu = 1 g/s), `species[1]` is S
     * (default m = 0.025 g, D = 0.5 cm, mu = 1 g/s).
     */
    struct shaketray_species_params species[2];
    /**
     * Coefficients of restitution e, `restitution[i][j]` for species i and j, in (0, 1];
     * must be symmetric (default e_LL = 0.2, e_LS = e_SL = 0.5, e_SS = 0.9).
     */
    double restitution[2][2];
    /**
     * Start tau of the 1D averaging window of x_ave^L and the MSD, s (default 100).
     */
    double meter_start;
    /**
     * End T of that window, s (default 200); 0 <= meter_start <= meter_end.
     */
    double meter_end;
    /**
     * Neighbour-list skin, cm; 0 (the default) means 0.35 of the larger diameter, and
     * at most (W/2 - D_max)/2. Changes speed only, never results.
     */
    double neighbour_skin;
    /**
     * Deepest pair overlap a step accepts, as a fraction of the pair's contact distance,
     * in (0, 1) (default 0.9); a deeper one stops the run with
     * `SHAKETRAY_STATUS_SIMULATION_FAILED`.
     */
    double overlap_limit;
    /**
     * Largest overlap the random placement leaves, as a fraction of the pair's smaller
     * diameter (> 0, default 0.01).
     */
    double placement_tolerance;
    /**
     * Relaxation iterations of one pass of the random placement (default 100000); it
     * makes up to 6 passes, each growing the jammed packing again, before
     * `SHAKETRAY_STATUS_PLACEMENT_FAILED`.
     */
    uint32_t placement_max_iterations;
} shaketray_params;

/**
 * What a system is and where it stands, read with `shaketray_get_info` (set `size`
 * first): every read that cannot fail on a live handle, in one struct.
 */
typedef struct shaketray_info {
    /**
     * `sizeof(shaketray_info)`, set by the caller.
     */
    uint32_t size;
    /**
     * 1 or 2.
     */
    uint32_t dimension;
    /**
     * Whether the system holds a state it can step (false before a state is set, after
     * a state failed to load, and after a failed step).
     */
    bool ready;
    /**
     * Particle capacity of the system's tier.
     */
    uint64_t capacity;
    /**
     * Number of particles (0 before a state is set).
     */
    uint64_t particles;
    /**
     * Of them, L particles.
     */
    uint64_t large;
    /**
     * Of them, S particles.
     */
    uint64_t small;
    /**
     * Step count n.
     */
    uint64_t step;
    /**
     * Simulated time t = n dt, s.
     */
    double time;
    /**
     * States the 1D agglutination meter has sampled (0 in 2D, or when no meter runs).
     */
    uint64_t meter_samples;
} shaketray_info;

/**
 * Work counters of a system, read with `shaketray_get_counters` (set `size` first).
 */
typedef struct shaketray_counters {
    /**
     * `sizeof(shaketray_counters)`, set by the caller.
     */
    uint32_t size;
    /**
     * Pairs in contact at the last force evaluation.
     */
    uint64_t contacts;
    /**
     * Pairs held in the neighbour list.
     */
    uint64_t listed_pairs;
    /**
     * Neighbour-list builds since the state was set.
     */
    uint64_t neighbour_builds;
    /**
     * Builds that overflowed the pair storage and fell back to an exact list.
     */
    uint64_t neighbour_fallbacks;
    /**
     * Largest pair overlap at the last force evaluation, cm.
     */
    double deepest_overlap;
    /**
     * Largest pair overlap at any force evaluation since the state was set, cm.
     */
    double deepest_overlap_seen;
    /**
     * Relaxation iterations of the random placement that made the state (0 for other
     * states).
     */
    uint64_t placement_iterations;
    /**
     * Largest overlap the placement left, as a fraction of the pair's smaller diameter
     * (0 for other states).
     */
    double placement_max_overlap;
} shaketray_counters;

/**
 * Where the time went, in seconds of wall time, since the state was set (by a
 * `shaketray_set_*` call or `shaketray_snapshot_restore`), as Box2D's `b2Profile` and
 * LAMMPS's end-of-run breakdown. Read with `shaketray_get_profile` (set `size` first).
 * Timing changes no result. On wasm32-unknown-unknown, which has no clock, every time
 * is 0 (the counts are kept).
 */
typedef struct shaketray_profile {
    /**
     * `sizeof(shaketray_profile)`, set by the caller.
     */
    uint32_t size;
    /**
     * Steps taken through `shaketray_step`.
     */
    uint64_t steps;
    /**
     * Wall time inside `shaketray_step`, s: the three phases below, the 1D meter, and
     * the rest (loop overhead, clock reads).
     */
    double step_seconds;
    /**
     * The neighbour check, the neighbour-list builds and the near-list filtering, s.
     */
    double neighbour_seconds;
    /**
     * The contact forces, s.
     */
    double force_seconds;
    /**
     * The half kicks, the drift and the tray friction, s.
     */
    double integration_seconds;
    /**
     * The 1D agglutination meter's sampling after each step, s (0 in 2D).
     */
    double meter_seconds;
    /**
     * Calls of `shaketray_order_parameter`.
     */
    uint64_t order_parameter_calls;
    /**
     * The time spent in them, s.
     */
    double order_parameter_seconds;
    /**
     * The `shaketray_set_*` or `shaketray_snapshot_restore` call that made the state
     * (the random placement, for a random state), s.
     */
    double placement_seconds;
} shaketray_profile;

#ifdef __cplusplus
extern "C" {
#endif // __cplusplus

/**
 * The library's version, e.g. "0.1.0": a static NUL-terminated string, never NULL, owned
 * by the library (do not free it).
 */
const char *shaketray_version(void);

/**
 * A one-sentence description of a status code, e.g. "the buffer is too small", or
 * "unknown status code" for a value that is not one. A static NUL-terminated string,
 * never NULL, owned by the library.
 */
const char *shaketray_status_message(int32_t status);

/**
 * The name of a status code, e.g. "SHAKETRAY_STATUS_BUFFER_TOO_SMALL", or
 * "SHAKETRAY_STATUS_UNKNOWN" for a value that is not one. A static NUL-terminated string,
 * never NULL, owned by the library.
 */
const char *shaketray_status_name(int32_t status);

/**
 * The detailed message of the last failed call, with the values involved (e.g.
 * "mass m_S = -2 must be positive"): the last one on the handle `sys`, or, when `sys` is
 * NULL, the last one on the calling thread among calls that had no live handle to record
 * it on (`shaketray_new`, `shaketray_init_in`, `shaketray_params_*`, calls given a NULL
 * or bad handle). A successful call does not clear it; the empty string means no call
 * has failed yet. This function never records a message itself.
 *
 * `buf` receives the message, cut to `len - 1` bytes if needed and NUL-terminated
 * whenever `len > 0`; `buf` may be NULL only when `len` is 0 (a size query). `needed`,
 * if not NULL, receives the message's full length in bytes, without the NUL.
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_BUFFER_TOO_SMALL` (the message was
 * cut), `SHAKETRAY_STATUS_NULL_POINTER` (`buf` NULL with `len > 0`) or
 * `SHAKETRAY_STATUS_BAD_HANDLE`. A message is at most 512 bytes.
 */
shaketray_status shaketray_last_error(const struct shaketray_system *sys,
                                      char *buf,
                                      size_t len,
                                      size_t *needed);

/**
 * Fill `*out` with the paper's parameters (Table 1) for `dimension` 2 (W = 40 cm) or
 * 1 (the Fig. 5 line, W = 20 cm): dt = 1e-4 s, k = 1e4 dyn/cm, A = 10 cm, nu = 2 Hz;
 * L: m = 1 g, D = 1 cm, mu = 1 g/s; S: m = 0.025 g, D = 0.5 cm, mu = 1 g/s; e_LL = 0.2,
 * e_LS = 0.5, e_SS = 0.9; the 1D window [tau, T] = [100, 200] s; automatic neighbour
 * skin, overlap limit 0.9, placement tolerance 0.01 and 100000 iterations. Set
 * `out->size` first (`shaketray_params p = {.size = sizeof p};`); the fields within it are
 * written, the size is left as it is. Change any field afterwards. `*out` is caller
 * memory (no allocation).
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
 * `SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE` or `SHAKETRAY_STATUS_INVALID_ARGUMENT`
 * (dimension other than 1 or 2).
 */
shaketray_status shaketray_params_default(uint32_t dimension, struct shaketray_params *out);

/**
 * Check every field of `*params` as a system would, without creating one. The first
 * problem found is the status and the message (read it with
 * `shaketray_last_error(NULL, ...)`).
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER` or
 * `SHAKETRAY_STATUS_INVALID_PARAMS`.
 */
shaketray_status shaketray_params_validate(const struct shaketray_params *params);

/**
 * The particle counts of area fractions (rho_L, rho_S) in 2D: N = round(rho 4 W^2 /
 * (pi D^2)) per species (611 L + 2037 S for the paper's default (0.30, 0.25) at W = 40).
 * `n_large` and `n_small` receive them.
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
 * `SHAKETRAY_STATUS_INVALID_PARAMS`, `SHAKETRAY_STATUS_WRONG_DIMENSION` (1D params) or
 * `SHAKETRAY_STATUS_INVALID_ARGUMENT` (a fraction outside [0, 1), or a sum past the
 * densest packing).
 */
shaketray_status shaketray_counts_for_area_fractions(const struct shaketray_params *params,
                                                     double rho_large,
                                                     double rho_small,
                                                     size_t *n_large,
                                                     size_t *n_small);

/**
 * The bytes and alignment that `shaketray_init_in` needs for a system of `dimension`
 * (1 or 2) holding up to `capacity` particles. Capacity comes in fixed tiers (2D: 8192,
 * 262144; 1D: 4096, 262144): the smallest that fits is used, and the size is that of the
 * tier (in this version about 1.2 MB for 2D up to 8192 particles and 38 MB up to 262144;
 * 0.5 MB and 29 MB in 1D).
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
 * `SHAKETRAY_STATUS_INVALID_ARGUMENT` (dimension) or `SHAKETRAY_STATUS_CAPACITY_EXCEEDED`
 * (more than `SHAKETRAY_MAX_PARTICLES`).
 */
shaketray_status shaketray_system_size(uint32_t dimension,
                                       size_t capacity,
                                       size_t *size,
                                       size_t *align);

/**
 * Allocate an empty system (no state yet: set one with `shaketray_set_*` or
 * `shaketray_snapshot_restore`) with the parameters `*params` (copied) and room for
 * `capacity` particles (rounded up to a tier, see `shaketray_system_size`; the memory is
 * zeroed pages, so a large tier costs only what is used). On success `*out` is a new
 * handle, owned by the caller, to be released with `shaketray_free`; on failure `*out` is
 * NULL and nothing is allocated.
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
 * `SHAKETRAY_STATUS_INVALID_PARAMS`, `SHAKETRAY_STATUS_CAPACITY_EXCEEDED` or
 * `SHAKETRAY_STATUS_OUT_OF_MEMORY`.
 */
shaketray_status shaketray_new(const struct shaketray_params *params,
                               size_t capacity,
                               struct shaketray_system **out);

/**
 * Make an empty system (as `shaketray_new`) in caller memory, for callers without a
 * heap: `memory` must be `memory_size` bytes, at least the size and aligned to the
 * alignment that `shaketray_system_size(params->dimension, capacity, ...)` gives. The
 * library zeroes that much of it and never allocates. On success `*out` is the handle
 * (equal to `memory`), on failure NULL. The handle lives until `shaketray_free`, after
 * which the memory is the caller's again (and calls on the stale handle answer
 * `SHAKETRAY_STATUS_BAD_HANDLE` while the memory is unchanged). The memory must stay
 * valid and unmoved meanwhile.
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
 * `SHAKETRAY_STATUS_INVALID_PARAMS`, `SHAKETRAY_STATUS_CAPACITY_EXCEEDED`,
 * `SHAKETRAY_STATUS_BUFFER_TOO_SMALL` (`memory_size` too small) or
 * `SHAKETRAY_STATUS_INVALID_ARGUMENT` (`memory` misaligned).
 */
shaketray_status shaketray_init_in(void *memory,
                                   size_t memory_size,
                                   const struct shaketray_params *params,
                                   size_t capacity,
                                   struct shaketray_system **out);

/**
 * Release a system: free it if `shaketray_new` allocated it; for `shaketray_init_in`
 * the memory becomes the caller's again. NULL is ignored. Using `sys` afterwards is the
 * caller's error (for an allocated handle the library may not detect it).
 *
 * Returns `SHAKETRAY_STATUS_OK` or `SHAKETRAY_STATUS_BAD_HANDLE` (nothing is done).
 */
shaketray_status shaketray_free(struct shaketray_system *sys);

/**
 * Replace the state by the random state of area fractions (rho_L, rho_S) from `seed`
 * (2D only): uniform random positions relaxed until no pair overlaps by more than
 * `placement_tolerance` of its smaller diameter, at rest, step 0. The particles are
 * numbered in a row-major scan of the box, neighbours near in memory (read their species
 * with `shaketray_copy_species`). A refused argument (area fractions or counts out of
 * range, more particles than the capacity, more disc area than the densest packing)
 * changes nothing: the state before the call, and its meter, stay. A placement that fails
 * or a placed state whose first force evaluation fails leaves the system empty (not
 * ready): set a state again.
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
 * `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_WRONG_DIMENSION`,
 * `SHAKETRAY_STATUS_INVALID_ARGUMENT`, `SHAKETRAY_STATUS_CAPACITY_EXCEEDED`,
 * `SHAKETRAY_STATUS_PLACEMENT_FAILED` or `SHAKETRAY_STATUS_SIMULATION_FAILED` (the
 * first force evaluation of the placed state failed: forces that overflow, e.g. a tray
 * speed 2 pi A nu past the largest double).
 */
shaketray_status shaketray_set_area_fractions(struct shaketray_system *sys,
                                              double rho_large,
                                              double rho_small,
                                              uint64_t seed);

/**
 * Replace the state by a random state of `n_large` L and `n_small` S particles from
 * `seed` (1D or 2D; as `shaketray_set_area_fractions`; in 1D the L particles come
 * first). A refused argument changes nothing; a failed placement leaves the system
 * empty.
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
 * `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_CAPACITY_EXCEEDED`,
 * `SHAKETRAY_STATUS_PLACEMENT_FAILED` (also at once for counts that cannot fit: more
 * disc area than the densest packing, more diameter than the line) or
 * `SHAKETRAY_STATUS_SIMULATION_FAILED` (as for `shaketray_set_area_fractions`).
 */
shaketray_status shaketray_set_random(struct shaketray_system *sys,
                                      size_t n_large,
                                      size_t n_small,
                                      uint64_t seed);

/**
 * Replace the state by the 1D unmixed block (1D only): L centres one D_L apart from
 * x = 0, S particles spread evenly over the rest of the line, all at rest, step 0. A
 * refused argument (a 2D system, more particles than the capacity, a block that does not
 * fit) changes nothing; a block whose first force evaluation fails leaves the system
 * empty.
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
 * `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_WRONG_DIMENSION`,
 * `SHAKETRAY_STATUS_CAPACITY_EXCEEDED`, `SHAKETRAY_STATUS_PLACEMENT_FAILED` (the block
 * does not fit on the line) or `SHAKETRAY_STATUS_SIMULATION_FAILED` (the block's first
 * force evaluation failed: overlapping particles where the line is too long for the
 * fixed-point positions to separate them, or forces that overflow).
 */
shaketray_status shaketray_set_block(struct shaketray_system *sys, size_t n_large, size_t n_small);

/**
 * Replace the state by `n` given particles (copied): `species[n]` codes
 * (`SHAKETRAY_SPECIES_LARGE` = 0, `SHAKETRAY_SPECIES_SMALL` = 1), `positions[n * D]` in
 * cm (particle-major: x0, y0, x1, y1, ... in 2D; any finite value, wrapped into [0, W)),
 * `velocities[n * D]` in cm/s, and the step count `step` (time is step * dt). The arrays
 * may be NULL when `n` is 0. A refused argument (a bad species code, a non-finite value,
 * more particles than the capacity) changes nothing; a state refused once loaded
 * (overlapping past the limit) leaves the system empty.
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
 * `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_CAPACITY_EXCEEDED`,
 * `SHAKETRAY_STATUS_INVALID_ARGUMENT` (a species code, a non-finite value, a misaligned
 * array) or `SHAKETRAY_STATUS_SIMULATION_FAILED` (the state overlaps past the limit).
 */
shaketray_status shaketray_set_explicit(struct shaketray_system *sys,
                                        size_t n,
                                        const uint8_t *species,
                                        const double *positions,
                                        const double *velocities,
                                        uint64_t step);

/**
 * Advance `steps` time steps of dt (velocity Verlet). A 1D system samples its
 * agglutination meter after every step. On failure the system stops where it failed.
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
 * `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_NOT_READY` or
 * `SHAKETRAY_STATUS_SIMULATION_FAILED`.
 */
shaketray_status shaketray_step(struct shaketray_system *sys, uint64_t steps);

/**
 * What the system is and where it stands (dimension, capacity, particle counts, step,
 * time, readiness, 1D meter samples) into `*out`; set `out->size` first
 * (`shaketray_info info = {.size = sizeof info};`).
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
 * `SHAKETRAY_STATUS_BAD_HANDLE` or `SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE`.
 */
shaketray_status shaketray_get_info(const struct shaketray_system *sys, struct shaketray_info *out);

/**
 * The system's parameters into `*out` (those it was created with; after
 * `shaketray_snapshot_restore`, the physical ones are the snapshot's); set `out->size`
 * first.
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
 * `SHAKETRAY_STATUS_BAD_HANDLE` or `SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE`.
 */
shaketray_status shaketray_get_params(const struct shaketray_system *sys,
                                      struct shaketray_params *out);

/**
 * The work counters into `*out`; set `out->size` first.
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
 * `SHAKETRAY_STATUS_BAD_HANDLE` or `SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE`.
 */
shaketray_status shaketray_get_counters(const struct shaketray_system *sys,
                                        struct shaketray_counters *out);

/**
 * Where the time went since the state was set (see `shaketray_profile`) into `*out`;
 * set `out->size` first.
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
 * `SHAKETRAY_STATUS_BAD_HANDLE` or `SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE`.
 */
shaketray_status shaketray_get_profile(const struct shaketray_system *sys,
                                       struct shaketray_profile *out);

/**
 * Copy the positions, in cm in [0, W), particle-major (x0, y0, x1, y1, ... in 2D), into
 * `buf`, which holds `len` doubles and must hold particle count * dimension. `needed`,
 * if not NULL, receives that number (also when the call fails for a small buffer). Query
 * the size with `buf` NULL and `len` 0.
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
 * `SHAKETRAY_STATUS_BAD_HANDLE` or `SHAKETRAY_STATUS_BUFFER_TOO_SMALL` (nothing written).
 */
shaketray_status shaketray_copy_positions(const struct shaketray_system *sys,
                                          double *buf,
                                          size_t len,
                                          size_t *needed);

/**
 * Copy the velocities, in cm/s, particle-major, into `buf` (as
 * `shaketray_copy_positions`).
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
 * `SHAKETRAY_STATUS_BAD_HANDLE` or `SHAKETRAY_STATUS_BUFFER_TOO_SMALL` (nothing written).
 */
shaketray_status shaketray_copy_velocities(const struct shaketray_system *sys,
                                           double *buf,
                                           size_t len,
                                           size_t *needed);

/**
 * Copy the species codes (0 = L, 1 = S), one byte per particle, into `buf`, which holds
 * `len` bytes and must hold the particle count (`needed` and size queries as
 * `shaketray_copy_positions`).
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
 * `SHAKETRAY_STATUS_BAD_HANDLE` or `SHAKETRAY_STATUS_BUFFER_TOO_SMALL` (nothing written).
 */
shaketray_status shaketray_copy_species(const struct shaketray_system *sys,
                                        uint8_t *buf,
                                        size_t len,
                                        size_t *needed);

/**
 * The order parameter Phi (Eq. 7 of the paper) on an M x M grid (M = 40 in the paper)
 * into `*out`, in [-1, 1]: near +1 for stripes parallel to the oscillation (along x),
 * near -1 for stripes perpendicular to it (MODEL.md section 5). 2D only; needs
 * 2 M^2 <= the cell capacity (M <= 64 up to 8192 particles).
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
 * `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_WRONG_DIMENSION`,
 * `SHAKETRAY_STATUS_INVALID_ARGUMENT` (M = 0) or `SHAKETRAY_STATUS_CAPACITY_EXCEEDED`.
 */
shaketray_status shaketray_order_parameter(const struct shaketray_system *sys,
                                           uint32_t m,
                                           double *out);

/**
 * The current spacing of the L particles along the 1D line, (x^L_last - x^L_first mod
 * W) / (N_L - 1), in cm, into `*out` (the integrand of Eq. 8). 1D only.
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
 * `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_WRONG_DIMENSION` or
 * `SHAKETRAY_STATUS_NO_VALUE` (fewer than 2 L particles).
 */
shaketray_status shaketray_large_spacing(const struct shaketray_system *sys, double *out);

/**
 * x_ave^L (Eq. 8), in cm, into `*out`: the mean L spacing over the steps of the window
 * [tau, T] = [meter_start, meter_end] taken so far. The meter samples the state after
 * every step (and the initial state) whose time lies in the window; it holds up to 4096
 * L particles. It restarts when a state is set or a snapshot restored. 1D only.
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
 * `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_WRONG_DIMENSION`,
 * `SHAKETRAY_STATUS_NOT_READY`, `SHAKETRAY_STATUS_NO_VALUE` (no sample yet, or fewer
 * than 2 L particles) or `SHAKETRAY_STATUS_CAPACITY_EXCEEDED` (more than 4096 L).
 */
shaketray_status shaketray_mean_large_spacing(const struct shaketray_system *sys, double *out);

/**
 * The MSD of the L particles relative to their centre of mass, in cm^2, averaged over
 * the window [tau, T] so far (defined in the README; sampled as
 * `shaketray_mean_large_spacing`), into `*out`. 1D only.
 *
 * Returns the statuses of `shaketray_mean_large_spacing`.
 */
shaketray_status shaketray_msd(const struct shaketray_system *sys, double *out);

/**
 * The 64-bit state hash (FNV-1a over the canonical state: parameters, step count, and
 * each particle's species, fixed-point coordinates, velocity and carried force) into
 * `*out`. Equal hashes mean bit-identical states; it is the same on every platform and
 * build, and equals the Rust kernel's `System::state_hash`.
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER` or
 * `SHAKETRAY_STATUS_BAD_HANDLE`.
 */
shaketray_status shaketray_state_hash(const struct shaketray_system *sys, uint64_t *out);

/**
 * Write a snapshot of the whole state into `buf` (`len` bytes): the kernel's snapshot
 * format (`kernel/src/snapshot.rs`; 176 + 49 n bytes in 2D, 176 + 25 n in 1D, with a
 * checksum), readable by the Rust kernel too. `size`, if not NULL, receives the bytes
 * needed (also when `buf` is too small); query it with `buf` NULL and `len` 0. The 1D
 * meter's running sums are not part of a snapshot: save them with
 * `shaketray_meter_write`.
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
 * `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_NOT_READY` (no state to write) or
 * `SHAKETRAY_STATUS_BUFFER_TOO_SMALL`.
 */
shaketray_status shaketray_snapshot_write(const struct shaketray_system *sys,
                                          uint8_t *buf,
                                          size_t len,
                                          size_t *size);

/**
 * Replace the state by the snapshot in `buf` (`len` bytes, exactly a snapshot), written
 * by `shaketray_snapshot_write` or the Rust kernel. Stepping on is bit-identical to never
 * having stopped. The snapshot brings its physical parameters; the handle keeps its
 * meter window and placement options. Everything is checked before anything is changed:
 * a snapshot refused with a `SHAKETRAY_STATUS_SNAPSHOT_*` status leaves the system as it
 * was. The one exception is `SHAKETRAY_STATUS_SIMULATION_FAILED`: the particles in
 * contact overflow this system's pair storage, which shows only once the state is loaded
 * (hundreds of particles piled on one point: no state a run reaches); the system is then
 * left empty (not ready). The 1D meter restarts empty at the
 * restored step, so its averages equal an uninterrupted run's only when the snapshot was
 * taken no later than the window's start tau; for a later snapshot, restore the meter
 * saved with it (`shaketray_meter_restore`) next.
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
 * `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_SNAPSHOT_TRUNCATED`,
 * `SHAKETRAY_STATUS_SNAPSHOT_CORRUPT`, `SHAKETRAY_STATUS_SNAPSHOT_INCOMPATIBLE` or
 * `SHAKETRAY_STATUS_SIMULATION_FAILED` (see above).
 */
shaketray_status shaketray_snapshot_restore(struct shaketray_system *sys,
                                            const uint8_t *buf,
                                            size_t len);

/**
 * Write the 1D meter's running sums (the saved-state format of the kernel's
 * `AgglutinationMeter`, `kernel/src/meter.rs`: 68 + 8 N_L bytes once the window has
 * started, 68 before, with a checksum) into `buf` (`len` bytes). With a snapshot written
 * at the same step, it lets a run stopped inside the window [tau, T] continue
 * bit-exactly: restore the snapshot, then the meter (`shaketray_meter_restore`). `size`,
 * if not NULL, receives the bytes needed (also when `buf` is too small); query it with
 * `buf` NULL and `len` 0.
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
 * `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_WRONG_DIMENSION` (a 2D system),
 * `SHAKETRAY_STATUS_NOT_READY` (no state), `SHAKETRAY_STATUS_NO_VALUE` (fewer than 2 L
 * particles: no meter runs), `SHAKETRAY_STATUS_CAPACITY_EXCEEDED` (more L particles than
 * the meter holds) or `SHAKETRAY_STATUS_BUFFER_TOO_SMALL`.
 */
shaketray_status shaketray_meter_write(const struct shaketray_system *sys,
                                       uint8_t *buf,
                                       size_t len,
                                       size_t *size);

/**
 * Replace the 1D meter's running sums by the saved state in `buf` (`len` bytes, exactly
 * what `shaketray_meter_write` wrote). It must continue the system as it stands: same
 * window (tau, T and dt), saved at the system's step (the step of the snapshot just
 * restored), and following as many L particles. Everything is checked before anything is
 * changed: a refused state leaves the meter as it was.
 *
 * Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
 * `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_WRONG_DIMENSION`,
 * `SHAKETRAY_STATUS_NOT_READY`, `SHAKETRAY_STATUS_NO_VALUE`,
 * `SHAKETRAY_STATUS_CAPACITY_EXCEEDED` (as for `shaketray_meter_write`),
 * `SHAKETRAY_STATUS_SNAPSHOT_TRUNCATED`, `SHAKETRAY_STATUS_SNAPSHOT_CORRUPT` (damaged
 * bytes) or `SHAKETRAY_STATUS_SNAPSHOT_INCOMPATIBLE` (another format version, another
 * window, saved at another step, or for another number of L particles).
 */
shaketray_status shaketray_meter_restore(struct shaketray_system *sys,
                                         const uint8_t *buf,
                                         size_t len);

#ifdef __cplusplus
}  // extern "C"
#endif  // __cplusplus

#endif  /* SHAKETRAY_H */
