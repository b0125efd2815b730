// The paper's default case through the C ABI from C++ (RAII wrapper in shaketray.hpp):
// (rho_L, rho_S) = (0.30, 0.25), W = 40 cm, seed 1, STEPS steps (default 1000); prints
// Phi (M = 40) and the state hash, then shows an error arriving as an exception.
//
// Build (from the repository root, after `cargo build --release -p shaketray-ffi`):
//   c++ -std=c++11 -Wall -Wextra -Werror -pedantic -Iinclude -Iexamples/cpp
//       examples/cpp/paper_default.cpp -Ltarget/release -lshaketray
//       -Wl,-rpath,"$PWD/target/release" -o paper_default_cpp      (one line)
// Run:  ./paper_default_cpp [STEPS]
#include <cinttypes>
#include <cstdio>
#include <cstdlib>

#include "shaketray.hpp"

int main(int argc, char **argv) {
    uint64_t steps = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 1000;
    try {
        shaketray_params params = shaketray::default_params(2);
        std::pair<size_t, size_t> counts =
            shaketray::counts_for_area_fractions(params, 0.30, 0.25);
        shaketray::System sys(params, counts.first + counts.second);
        sys.set_area_fractions(0.30, 0.25, 1);
        sys.step(steps);
        std::printf("shaketray %s (C++): %zu particles, %" PRIu64 " steps, t = %g s\n",
                    shaketray_version(), sys.size(), sys.step_count(), sys.time());
        std::printf("phi_m40 = %.17g\n", sys.order_parameter(40));
        std::printf("hash = 0x%016" PRIx64 "\n", sys.state_hash());

        // A snapshot round trip continues bit-identically.
        std::vector<uint8_t> snap = sys.snapshot();
        shaketray::System copy(params, sys.size());
        copy.restore(snap);
        if (copy.state_hash() != sys.state_hash()) {
            std::fprintf(stderr, "snapshot round trip changed the state\n");
            return 1;
        }

        // Errors are exceptions carrying the library's message.
        params.species[SHAKETRAY_SPECIES_SMALL].mass = -2.0;
        try {
            shaketray::System refused(params, sys.size());
            std::fprintf(stderr, "negative mass was accepted\n");
            return 1;
        } catch (const shaketray::Error &e) {
            std::printf("refused as expected: %s\n", e.what());
        }
    } catch (const shaketray::Error &e) {
        std::fprintf(stderr, "%s\n", e.what());
        return 1;
    }
    return 0;
}
