// A small RAII wrapper over the shaketray C ABI (C++11): shaketray::System owns a handle
// (move-only, freed by its destructor), and every failure throws shaketray::Error with
// the library's detailed message.
#ifndef SHAKETRAY_HPP
#define SHAKETRAY_HPP

#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "shaketray.h"

namespace shaketray {

class Error : public std::runtime_error {
  public:
    Error(shaketray_status status, const std::string &message)
        : std::runtime_error(std::string(shaketray_status_name(status)) + ": " + message),
          status_(status) {}
    shaketray_status status() const { return status_; }

  private:
    shaketray_status status_;
};

// Throw the failure of a call on `sys` (NULL: a call without a handle) as an Error.
inline void check(shaketray_status status, const shaketray_system *sys = nullptr) {
    if (status == SHAKETRAY_STATUS_OK) {
        return;
    }
    char message[512] = {0};
    shaketray_last_error(sys, message, sizeof message, nullptr);
    throw Error(status, message);
}

// The paper's parameters for dimension 1 or 2; change fields as needed.
inline shaketray_params default_params(uint32_t dimension) {
    shaketray_params p;
    check(shaketray_params_default(dimension, &p));
    return p;
}

class System {
  public:
    // The random 2D state of area fractions (rho_L, rho_S) from `seed`.
    static System area_fractions(const shaketray_params &p, double rho_l, double rho_s,
                                 uint64_t seed) {
        shaketray_system *h = nullptr;
        check(shaketray_new_area_fractions(&p, rho_l, rho_s, seed, &h));
        return System(h);
    }
    // An empty system (no state yet) of room for `capacity` particles, e.g. to restore a
    // snapshot into.
    static System empty(const shaketray_params &p, size_t capacity) {
        shaketray_system *h = nullptr;
        check(shaketray_new(&p, capacity, &h));
        return System(h);
    }
    // The 1D block state of n_l L and n_s S particles.
    static System block(const shaketray_params &p, size_t n_l, size_t n_s) {
        shaketray_system *h = nullptr;
        check(shaketray_new_block(&p, n_l, n_s, &h));
        return System(h);
    }

    System(System &&other) noexcept : handle_(other.handle_) { other.handle_ = nullptr; }
    System &operator=(System &&other) noexcept {
        std::swap(handle_, other.handle_);
        return *this;
    }
    System(const System &) = delete;
    System &operator=(const System &) = delete;
    ~System() { shaketray_free(handle_); }

    void step(uint64_t n) { check(shaketray_step(handle_, n), handle_); }

    double time() { return get<double>(shaketray_time); }
    uint64_t step_count() { return get<uint64_t>(shaketray_step_count); }
    size_t size() { return get<size_t>(shaketray_particle_count); }
    uint64_t state_hash() { return get<uint64_t>(shaketray_state_hash); }
    double order_parameter(uint32_t m = 40) {
        double phi = 0.0;
        check(shaketray_order_parameter(handle_, m, &phi), handle_);
        return phi;
    }
    shaketray_counters counters() { return get<shaketray_counters>(shaketray_get_counters); }

    // Positions (cm) and velocities (cm/s), particle-major.
    std::vector<double> positions() { return copy<double>(shaketray_copy_positions); }
    std::vector<double> velocities() { return copy<double>(shaketray_copy_velocities); }
    std::vector<uint8_t> species() { return copy<uint8_t>(shaketray_copy_species); }

    std::vector<uint8_t> snapshot() { return copy<uint8_t>(shaketray_snapshot_write); }
    void restore(const std::vector<uint8_t> &snap) {
        check(shaketray_snapshot_restore(handle_, snap.data(), snap.size()), handle_);
    }
    // The 1D meter's running sums; with a snapshot of the same step, restore the snapshot
    // and then the meter to continue a run stopped inside the window bit-exactly.
    std::vector<uint8_t> meter_state() { return copy<uint8_t>(shaketray_meter_write); }
    void restore_meter(const std::vector<uint8_t> &state) {
        check(shaketray_meter_restore(handle_, state.data(), state.size()), handle_);
    }

    shaketray_system *handle() { return handle_; }

  private:
    explicit System(shaketray_system *h) : handle_(h) {}

    template <typename T, typename F> T get(F f) {
        T value{};
        check(f(handle_, &value), handle_);
        return value;
    }
    // Query the size, then fill: the pattern of every variable-size output.
    template <typename T, typename F> std::vector<T> copy(F f) {
        size_t needed = 0;
        check(f(handle_, nullptr, 0, &needed), handle_);
        std::vector<T> out(needed);
        check(f(handle_, out.data(), out.size(), nullptr), handle_);
        return out;
    }

    shaketray_system *handle_;
};

}  // namespace shaketray

#endif  // SHAKETRAY_HPP
