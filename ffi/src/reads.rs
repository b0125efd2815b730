//! Reading a system: its info, params, counters and profile, its arrays, the observables
//! and the state hash.

use super::*;

/// The running 1D meter's (mean spacing, MSD), or why no meter runs, said of `what`.
pub(crate) fn running_meter(
    e: &dyn Engine,
    what: &str,
) -> Result<(Option<f64>, Option<f64>), Failure> {
    match e.reading() {
        Reading::NotLine => Err(fail!(
            WrongDimension,
            "{what} is a 1D observable; this system is 2D"
        )),
        Reading::NoState => Err(fail!(NotReady, "{what}: the system holds no state")),
        Reading::TooFew(n) => Err(fail!(
            NoValue,
            "{what} needs at least 2 large particles, the system has {n}"
        )),
        Reading::TooMany(n) => Err(fail!(
            CapacityExceeded,
            "{what}: the meter holds at most {} large particles, the system has {n}",
            meter::METER_CAPACITY
        )),
        Reading::LineOrder(i) => Err(fail!(
            NoValue,
            "{what} needs the large particles numbered in their order along the line; \
             particle {i} does not follow the one before it"
        )),
        Reading::Meter {
            mean_spacing, msd, ..
        } => Ok((mean_spacing, msd)),
    }
}

pub(crate) fn meter_value(
    e: &dyn Engine,
    what: &str,
    pick: impl Fn(Option<f64>, Option<f64>) -> Option<f64>,
) -> Result<f64, Failure> {
    let cfg = &e.head().config;
    let (mean_spacing, msd) = running_meter(e, what)?;
    pick(mean_spacing, msd).ok_or_else(|| {
        fail!(
            NoValue,
            "{what}: no sample yet; the averaging window [tau, T] = [{}, {}] s has not \
             started (t = {} s)",
            cfg.settings.meter_start,
            cfg.settings.meter_end,
            e.time()
        )
    })
}

/// What the system is and where it stands (dimension, capacity, particle counts, step,
/// time, readiness, 1D meter samples) into `*out`; set `out->size` first
/// (`shaketray_info info = {.size = sizeof info};`).
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE` or `SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE`.
#[no_mangle]
pub unsafe extern "C" fn shaketray_get_info(
    sys: *const shaketray_system,
    out: *mut shaketray_info,
) -> shaketray_status {
    // SAFETY: the *handle* promise for `sys` (`run_read`'s contract) and the *struct*
    // promise for `out` (`write_struct`'s).
    unsafe {
        run_read(sys, |e| {
            let counts = e.counts();
            let meter_samples = match e.reading() {
                Reading::Meter { samples, .. } => samples,
                _ => 0,
            };
            let info = shaketray_info {
                size: 0,
                dimension: e.head().config.dimension,
                ready: e.is_ready(),
                capacity: e.capacity() as u64,
                particles: e.len() as u64,
                large: counts.large as u64,
                small: counts.small as u64,
                step: e.step_count(),
                time: e.time(),
                meter_samples,
            };
            write_struct(out, "out", info)
        })
    }
}

/// The system's parameters into `*out` (those it was created with; after
/// `shaketray_snapshot_restore`, the physical ones are the snapshot's); set `out->size`
/// first.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE` or `SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE`.
#[no_mangle]
pub unsafe extern "C" fn shaketray_get_params(
    sys: *const shaketray_system,
    out: *mut shaketray_params,
) -> shaketray_status {
    // SAFETY: the *handle* promise for `sys` (`run_read`'s contract) and the *struct*
    // promise for `out` (`write_struct`'s).
    unsafe {
        run_read(sys, |e| {
            write_struct(out, "out", params_of(&e.head().config))
        })
    }
}

/// The work counters into `*out`; set `out->size` first.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE` or `SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE`.
#[no_mangle]
pub unsafe extern "C" fn shaketray_get_counters(
    sys: *const shaketray_system,
    out: *mut shaketray_counters,
) -> shaketray_status {
    // SAFETY: the *handle* promise for `sys` (`run_read`'s contract) and the *struct*
    // promise for `out` (`write_struct`'s).
    unsafe {
        run_read(sys, |e| {
            let c = e.counters();
            let p = e.head().placement;
            let counters = shaketray_counters {
                size: 0,
                contacts: c.contacts,
                listed_pairs: c.listed_pairs,
                neighbour_builds: c.neighbour_builds,
                neighbour_fallbacks: c.neighbour_fallbacks,
                deepest_overlap: c.deepest_overlap,
                deepest_overlap_seen: c.deepest_overlap_seen,
                placement_iterations: u64::from(p.iterations),
                placement_max_overlap: p.max_overlap_fraction,
            };
            write_struct(out, "out", counters)
        })
    }
}

/// Where the time went since the state was set (see `shaketray_profile`) into `*out`;
/// set `out->size` first.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE` or `SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE`.
#[no_mangle]
pub unsafe extern "C" fn shaketray_get_profile(
    sys: *const shaketray_system,
    out: *mut shaketray_profile,
) -> shaketray_status {
    // SAFETY: the *handle* promise for `sys` (`run_read`'s contract) and the *struct*
    // promise for `out` (`write_struct`'s).
    unsafe {
        run_read(sys, |e| {
            let p = &e.head().profile;
            let profile = shaketray_profile {
                size: 0,
                steps: p.steps,
                step_seconds: p.step,
                neighbour_seconds: p.phases.neighbours,
                force_seconds: p.phases.forces,
                integration_seconds: p.phases.integration,
                meter_seconds: p.phases.sampling,
                order_parameter_calls: p.order_parameter_calls,
                order_parameter_seconds: p.order_parameter,
                placement_seconds: p.placement,
            };
            write_struct(out, "out", profile)
        })
    }
}

/// Copy the positions, in cm in [0, W), particle-major (x0, y0, x1, y1, ... in 2D), into
/// `buf`, which holds `len` doubles and must hold particle count * dimension. `needed`,
/// if not NULL, receives that number (also when the call fails for a small buffer). Query
/// the size with `buf` NULL and `len` 0.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE` or `SHAKETRAY_STATUS_BUFFER_TOO_SMALL` (nothing written).
#[no_mangle]
pub unsafe extern "C" fn shaketray_copy_positions(
    sys: *const shaketray_system,
    buf: *mut f64,
    len: usize,
    needed: *mut usize,
) -> shaketray_status {
    // SAFETY: the *handle*, *array* (`buf`, `len` doubles) and *output* (`needed`) promises
    // are `copy_per_axis`'s contract; it calls the write only with a `buf` that
    // `out_buffer` found non-NULL, aligned and holding len() * D doubles, as
    // `write_positions` needs.
    unsafe { copy_per_axis(sys, buf, len, needed, |e, out| e.write_positions(out)) }
}

/// Copy the velocities, in cm/s, particle-major, into `buf` (as
/// `shaketray_copy_positions`).
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE` or `SHAKETRAY_STATUS_BUFFER_TOO_SMALL` (nothing written).
#[no_mangle]
pub unsafe extern "C" fn shaketray_copy_velocities(
    sys: *const shaketray_system,
    buf: *mut f64,
    len: usize,
    needed: *mut usize,
) -> shaketray_status {
    // SAFETY: the *handle*, *array* (`buf`, `len` doubles) and *output* (`needed`) promises
    // are `copy_per_axis`'s contract; it calls the write only with a `buf` that
    // `out_buffer` found non-NULL, aligned and holding len() * D doubles, as
    // `write_velocities` needs.
    unsafe { copy_per_axis(sys, buf, len, needed, |e, out| e.write_velocities(out)) }
}

/// What `shaketray_copy_positions` and `shaketray_copy_velocities` share: one double per
/// particle and axis, checked against `len`, written by `write` into a buffer that holds
/// them all. `write` is called at most once, with a `buf` that is not NULL, is aligned and
/// holds at least len() * D doubles.
///
/// # Safety
/// The *handle* promise for `sys`, the *array* promise for `buf` (`len` doubles) and the
/// *output* promise for `needed` (see [`boundary`]).
pub(crate) unsafe fn copy_per_axis(
    sys: *const shaketray_system,
    buf: *mut f64,
    len: usize,
    needed: *mut usize,
    write: impl FnOnce(&dyn Engine, *mut f64),
) -> shaketray_status {
    // SAFETY: the *handle* promise for `sys` is `run_read`'s contract and the *output*
    // promise for `needed` is `put_opt`'s.
    unsafe {
        run_read(sys, |e| {
            let n = e.len() * e.head().config.dimension as usize;
            put_opt(needed, "needed", n)?;
            if let Some(buf) = out_buffer(buf, len, n, "buf")? {
                write(e, buf);
            }
            Ok(())
        })
    }
}

/// Copy the species codes (0 = L, 1 = S), one byte per particle, into `buf`, which holds
/// `len` bytes and must hold the particle count (`needed` and size queries as
/// `shaketray_copy_positions`).
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE` or `SHAKETRAY_STATUS_BUFFER_TOO_SMALL` (nothing written).
#[no_mangle]
pub unsafe extern "C" fn shaketray_copy_species(
    sys: *const shaketray_system,
    buf: *mut u8,
    len: usize,
    needed: *mut usize,
) -> shaketray_status {
    // SAFETY: the *handle* promise for `sys` (`run_read`'s contract), the *output* promise
    // for `needed` (`put_opt`'s), and the *array* promise for `buf`: `out_buffer` found it
    // non-NULL and holding at least `codes.len()` bytes, in the caller's memory, so
    // disjoint from the codes, which are in the handle.
    unsafe {
        run_read(sys, |e| {
            let codes = e.species_codes();
            put_opt(needed, "needed", codes.len())?;
            if let Some(buf) = out_buffer(buf, len, codes.len(), "buf")? {
                core::ptr::copy_nonoverlapping(codes.as_ptr(), buf, codes.len());
            }
            Ok(())
        })
    }
}

/// The order parameter Phi (Eq. 7 of the paper) on an M x M grid (M = 40 in the paper)
/// into `*out`, in [-1, 1]: near +1 for stripes parallel to the oscillation (along x),
/// near -1 for stripes perpendicular to it (MODEL.md section 5). 2D only; needs
/// 2 M^2 <= the cell capacity (M <= 64 up to 8192 particles).
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_WRONG_DIMENSION`,
/// `SHAKETRAY_STATUS_INVALID_ARGUMENT` (M = 0) or `SHAKETRAY_STATUS_CAPACITY_EXCEEDED`.
#[no_mangle]
pub unsafe extern "C" fn shaketray_order_parameter(
    sys: *const shaketray_system,
    m: u32,
    out: *mut f64,
) -> shaketray_status {
    // SAFETY: the *handle* promise for `sys` and the *output* promise for `out`
    // (`read_into`'s contract).
    unsafe { read_into(sys, out, |e| Ok(e.order_parameter(m as usize)?)) }
}

/// The current spacing of the L particles along the 1D line, (x^L_last - x^L_first mod
/// W) / (N_L - 1), in cm, into `*out` (the integrand of Eq. 8). 1D only.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_WRONG_DIMENSION` or
/// `SHAKETRAY_STATUS_NO_VALUE` (fewer than 2 L particles).
#[no_mangle]
pub unsafe extern "C" fn shaketray_large_spacing(
    sys: *const shaketray_system,
    out: *mut f64,
) -> shaketray_status {
    // SAFETY: the *handle* promise for `sys` and the *output* promise for `out`
    // (`read_into`'s contract).
    unsafe { read_into(sys, out, |e| Ok(e.large_spacing()?)) }
}

/// x_ave^L (Eq. 8), in cm, into `*out`: the mean L spacing over the steps of the window
/// [tau, T] = [meter_start, meter_end] taken so far. The meter samples the state after
/// every step (and the initial state) whose time lies in the window; it holds up to 4096
/// L particles. It restarts when a state is set or a snapshot restored. 1D only.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_WRONG_DIMENSION`,
/// `SHAKETRAY_STATUS_NOT_READY`, `SHAKETRAY_STATUS_NO_VALUE` (no sample yet, or fewer
/// than 2 L particles) or `SHAKETRAY_STATUS_CAPACITY_EXCEEDED` (more than 4096 L).
#[no_mangle]
pub unsafe extern "C" fn shaketray_mean_large_spacing(
    sys: *const shaketray_system,
    out: *mut f64,
) -> shaketray_status {
    // SAFETY: the *handle* promise for `sys` and the *output* promise for `out`
    // (`read_into`'s contract).
    unsafe { read_into(sys, out, |e| meter_value(e, "x_ave^L", |mean, _| mean)) }
}

/// The MSD of the L particles relative to their centre of mass, in cm^2, averaged over
/// the window [tau, T] so far (defined in the README; sampled as
/// `shaketray_mean_large_spacing`), into `*out`. 1D only.
///
/// Returns the statuses of `shaketray_mean_large_spacing`.
#[no_mangle]
pub unsafe extern "C" fn shaketray_msd(
    sys: *const shaketray_system,
    out: *mut f64,
) -> shaketray_status {
    // SAFETY: the *handle* promise for `sys` and the *output* promise for `out`
    // (`read_into`'s contract).
    unsafe { read_into(sys, out, |e| meter_value(e, "the MSD", |_, msd| msd)) }
}

/// The 64-bit state hash (FNV-1a over the canonical state: parameters, step count, and
/// each particle's species, fixed-point coordinates, velocity and carried force) into
/// `*out`. Equal hashes mean bit-identical states; it is the same on every platform and
/// build, and equals the Rust kernel's `System::state_hash`.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER` or
/// `SHAKETRAY_STATUS_BAD_HANDLE`.
#[no_mangle]
pub unsafe extern "C" fn shaketray_state_hash(
    sys: *const shaketray_system,
    out: *mut u64,
) -> shaketray_status {
    // SAFETY: the *handle* promise for `sys` and the *output* promise for `out`
    // (`read_into`'s contract).
    unsafe { read_into(sys, out, |e| Ok(e.state_hash())) }
}
