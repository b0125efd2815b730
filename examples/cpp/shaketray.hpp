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

// A struct of this header's size (the header's "Structs": the library reads and writes
// only `size` bytes), the rest zero.
template <typename T> T sized() {
    T value{};
    value.size = sizeof value;
    return value;
}

// The paper's parameters for dimension 1 or 2; change fields as needed.
inline shaketray_params default_params(uint32_t dimension) {
    shaketray_params p = sized<shaketray_params>();
    check(shaketray_params_default(dimension, &p));
    return p;
}

// The particle counts (N_L, N_S) of area fractions (rho_L, rho_S) in 2D.
inline std::pair<size_t, size_t> counts_for_area_fractions(const shaketray_params &p,
                                                          double rho_l, double rho_s) {
    size_t n_l = 0, n_s = 0;
    check(shaketray_counts_for_area_fractions(&p, rho_l, rho_s, &n_l, &n_s));
    return std::make_pair(n_l, n_s);
}

// A system: made empty, with room for `capacity` particles, then given a state by one of
// the set_* calls or restore() (the C ABI's one way: shaketray_new, then shaketray_set_*).
class System {
  public:
    System(const shaketray_params &p, size_t capacity) : handle_(nullptr) {
        check(shaketray_new(&p, capacity, &handle_));
    }

    // The random 2D state of area fractions (rho_L, rho_S) from `seed`.
    System &set_area_fractions(double rho_l, double rho_s, uint64_t seed) {
        check(shaketray_set_area_fractions(handle_, rho_l, rho_s, seed), handle_);
        return *this;
    }
    // A random state of n_l L and n_s S particles from `seed` (1D or 2D).
    System &set_random(size_t n_l, size_t n_s, uint64_t seed) {
        check(shaketray_set_random(handle_, n_l, n_s, seed), handle_);
        return *this;
    }
    // The 1D block state of n_l L and n_s S particles.
    System &set_block(size_t n_l, size_t n_s) {
        check(shaketray_set_block(handle_, n_l, n_s), handle_);
        return *this;
    }
    // Given particles: species codes, positions and velocities particle-major, step n.
    System &set_explicit(const std::vector<uint8_t> &species, const std::vector<double> &x,
                         const std::vector<double> &v, uint64_t step) {
        check(shaketray_set_explicit(handle_, species.size(), species.data(), x.data(),
                                     v.data(), step),
              handle_);
        return *this;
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

    // Dimension, capacity, particle counts, step, time, readiness, meter samples.
    shaketray_info info() const { return get_struct<shaketray_info>(shaketray_get_info); }
    double time() const { return info().time; }
    uint64_t step_count() const { return info().step; }
    size_t size() const { return static_cast<size_t>(info().particles); }
    uint64_t state_hash() const {
        uint64_t h = 0;
        check(shaketray_state_hash(handle_, &h), handle_);
        return h;
    }
    double order_parameter(uint32_t m = 40) const {
        double phi = 0.0;
        check(shaketray_order_parameter(handle_, m, &phi), handle_);
        return phi;
    }
    shaketray_params params() const { return get_struct<shaketray_params>(shaketray_get_params); }
    shaketray_counters counters() const {
        return get_struct<shaketray_counters>(shaketray_get_counters);
    }
    // Where the time went since the state was set (seconds per phase).
    shaketray_profile profile() const {
        return get_struct<shaketray_profile>(shaketray_get_profile);
    }

    // Positions (cm) and velocities (cm/s), particle-major.
    std::vector<double> positions() const { return copy<double>(shaketray_copy_positions); }
    std::vector<double> velocities() const { return copy<double>(shaketray_copy_velocities); }
    std::vector<uint8_t> species() const { return copy<uint8_t>(shaketray_copy_species); }

    std::vector<uint8_t> snapshot() const { return copy<uint8_t>(shaketray_snapshot_write); }
    void restore(const std::vector<uint8_t> &snap) {
        check(shaketray_snapshot_restore(handle_, snap.data(), snap.size()), handle_);
    }
    // The 1D meter's running sums; with a snapshot of the same step, restore the snapshot
    // and then the meter to continue a run stopped inside the window bit-exactly.
    std::vector<uint8_t> meter_state() const { return copy<uint8_t>(shaketray_meter_write); }
    void restore_meter(const std::vector<uint8_t> &state) {
        check(shaketray_meter_restore(handle_, state.data(), state.size()), handle_);
    }

    shaketray_system *handle() { return handle_; }

  private:
    template <typename T, typename F> T get_struct(F f) const {
        T value = sized<T>();
        check(f(handle_, &value), handle_);
        return value;
    }
    // Query the size, then fill: the pattern of every variable-size output.
    template <typename T, typename F> std::vector<T> copy(F f) const {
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
