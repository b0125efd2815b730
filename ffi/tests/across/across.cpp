// The C++ end of the cross-process, cross-language snapshot test
// (ffi/tests/snapshot_across.sh), through the RAII wrapper examples/cpp/shaketray.hpp.
// Same arguments and output as ffi/examples/snapshot_across.rs:
//
//   across_cpp run    2d|1d STEPS        uninterrupted run from the initial state
//   across_cpp write  2d|1d STEPS FILE   the same, then the snapshot into FILE
//   across_cpp resume FILE STEPS         restore FILE in a fresh empty system, step on
//
// Each prints "hash = 0x..." (the state hash at the end).
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "shaketray.hpp"

namespace {

std::uint64_t steps_of(const std::string &arg) {
    std::size_t used = 0;
    unsigned long long v = std::stoull(arg, &used, 10);
    if (used != arg.size()) {
        throw std::runtime_error("STEPS = " + arg + " is not a number");
    }
    return v;
}

shaketray::System initial(const std::string &dim) {
    if (dim == "2d") {
        shaketray_params p = shaketray::default_params(2);
        std::pair<std::size_t, std::size_t> n = shaketray::counts_for_area_fractions(p, 0.30, 0.25);
        shaketray::System sys(p, n.first + n.second);
        sys.set_area_fractions(0.30, 0.25, 1);
        return sys;
    }
    if (dim == "1d") {
        shaketray::System sys(shaketray::default_params(1), 8 + 16);
        sys.set_block(8, 16);
        return sys;
    }
    throw std::runtime_error("give 2d or 1d, not " + dim);
}

// A little-endian integer of the snapshot header (kernel/src/snapshot.rs).
std::uint64_t header_le(const std::vector<std::uint8_t> &bytes, std::size_t at, std::size_t width) {
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < width; i++) {
        v |= static_cast<std::uint64_t>(bytes.at(at + i)) << (8 * i);
    }
    return v;
}

void finish(shaketray::System &sys, std::uint64_t steps, const char *file) {
    sys.step(steps);
    if (file != nullptr) {
        std::vector<std::uint8_t> snap = sys.snapshot();
        std::ofstream out(file, std::ios::binary);
        out.write(reinterpret_cast<const char *>(snap.data()),
                  static_cast<std::streamsize>(snap.size()));
        if (!out.flush()) {
            throw std::runtime_error(std::string("cannot write ") + file);
        }
    }
    std::printf("hash = 0x%016" PRIx64 "\n", sys.state_hash());
}

}  // namespace

int main(int argc, char **argv) {
    try {
        std::string mode = argc > 1 ? argv[1] : "";
        if (argc == 4 && mode == "run") {
            shaketray::System sys = initial(argv[2]);
            finish(sys, steps_of(argv[3]), nullptr);
        } else if (argc == 5 && mode == "write") {
            shaketray::System sys = initial(argv[2]);
            finish(sys, steps_of(argv[3]), argv[4]);
        } else if (argc == 4 && mode == "resume") {
            std::ifstream in(argv[2], std::ios::binary);
            std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                            std::istreambuf_iterator<char>());
            if (!in.good() && !in.eof()) {
                throw std::runtime_error(std::string("cannot read ") + argv[2]);
            }
            if (bytes.size() < 32) {
                throw std::runtime_error(std::string(argv[2]) + ": not a snapshot (too short)");
            }
            std::uint64_t dim = header_le(bytes, 12, 4);
            if (dim != 1 && dim != 2) {
                throw std::runtime_error(std::string(argv[2]) + ": not a 1D or 2D snapshot");
            }
            shaketray::System sys(shaketray::default_params(static_cast<std::uint32_t>(dim)),
                                  static_cast<std::size_t>(header_le(bytes, 24, 8)));
            sys.restore(bytes);
            finish(sys, steps_of(argv[3]), nullptr);
        } else {
            std::fprintf(stderr, "usage: across_cpp run 2d|1d STEPS | write 2d|1d STEPS FILE | "
                                 "resume FILE STEPS\n");
            return 1;
        }
    } catch (const std::exception &e) {
        std::fprintf(stderr, "across (C++): %s\n", e.what());
        return 1;
    }
    return 0;
}
