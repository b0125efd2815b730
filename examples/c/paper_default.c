/*
 * The paper's default case through the C ABI: (rho_L, rho_S) = (0.30, 0.25) on W = 40 cm
 * from seed 1, stepped STEPS steps (default 1000; 2000000 is the paper's t = 200 s),
 * printing Phi (M = 40) and the state hash.
 *
 * Build (from the repository root, after `cargo build --release -p shaketray-ffi`):
 *   static:  cc -std=c99 -Wall -Wextra -Werror -pedantic -Iinclude examples/c/paper_default.c \
 *                target/release/libshaketray.a -lpthread -ldl -lm -o paper_default
 *   dynamic: cc -std=c99 -Wall -Wextra -Werror -pedantic -Iinclude examples/c/paper_default.c \
 *                -Ltarget/release -lshaketray -Wl,-rpath,"$PWD/target/release" -o paper_default
 * Run:      ./paper_default [STEPS]
 */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>

#include "shaketray.h"

/* Print the failure (status name and the library's detailed message) and exit. */
static void check(shaketray_status status, const shaketray_system *sys, const char *what) {
    char message[512];
    if (status == SHAKETRAY_STATUS_OK) {
        return;
    }
    shaketray_last_error(sys, message, sizeof message, NULL);
    fprintf(stderr, "%s: %s: %s\n", what, shaketray_status_name(status), message);
    exit(1);
}

int main(int argc, char **argv) {
    uint64_t steps = argc > 1 ? strtoull(argv[1], NULL, 10) : 1000;
    /* Every struct carries its size (the header's "Structs"). */
    shaketray_params params = {.size = sizeof params};
    shaketray_info info = {.size = sizeof info};
    shaketray_system *sys = NULL;
    size_t n_large = 0, n_small = 0;
    double phi = 0.0;
    uint64_t hash = 0;

    check(shaketray_params_default(2, &params), NULL, "params");
    check(shaketray_counts_for_area_fractions(&params, 0.30, 0.25, &n_large, &n_small), NULL,
          "counts");
    check(shaketray_new(&params, n_large + n_small, &sys), NULL, "create");
    check(shaketray_set_area_fractions(sys, 0.30, 0.25, 1), sys, "place");
    check(shaketray_step(sys, steps), sys, "step");
    check(shaketray_get_info(sys, &info), sys, "info");
    check(shaketray_order_parameter(sys, 40, &phi), sys, "phi");
    check(shaketray_state_hash(sys, &hash), sys, "hash");

    printf("shaketray %s (C): %" PRIu64 " particles, %" PRIu64 " steps, t = %g s\n",
           shaketray_version(), info.particles, info.step, info.time);
    printf("phi_m40 = %.17g\n", phi);
    printf("hash = 0x%016" PRIx64 "\n", hash);
    check(shaketray_free(sys), NULL, "free");
    return 0;
}
