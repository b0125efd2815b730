//! Creating, releasing and stepping systems, and setting their state.

use super::*;

/// Allocate an empty system for `cfg` holding `capacity` particles.
pub(crate) fn allocate(cfg: Config, capacity: usize) -> Result<*mut Head, Failure> {
    let tier = tiers::pick_tier(cfg.dimension, capacity)?;
    // SAFETY: the layout has a non-zero size (a handle holds a head).
    let mem = unsafe { std::alloc::alloc_zeroed(tier.layout) };
    if mem.is_null() {
        return Err(fail!(
            OutOfMemory,
            "could not allocate {} bytes for a system of {} particles",
            tier.layout.size(),
            tier.tier.capacity().particles
        ));
    }
    // SAFETY: `mem` is not NULL (checked above) and fresh from `alloc_zeroed` of the
    // tier's layout: writable, aligned and zeroed for it, as `place` needs.
    Ok(unsafe { tiers::place(tier, mem, true, cfg) })
}

/// `given`: the caller gave the counts (`shaketray_*_random`), not area fractions.
pub(crate) fn set_random(
    e: &mut dyn Engine,
    counts: Counts,
    seed: u64,
    given: bool,
) -> Result<(), Failure> {
    match e.set_state(&Init::Random { counts, seed }) {
        // Counts that cannot fit (more disc area than the densest packing, more diameter
        // than the line) are refused before any relaxation: a placement that cannot
        // succeed, worded here with the counts these callers gave.
        Err(Error::TooDense { filled: value, .. }) if given => {
            let space = if e.head().config.dimension == 1 {
                "line"
            } else {
                "box"
            };
            Err(fail!(
                PlacementFailed,
                "N_L = {} and N_S = {} particles cannot be placed: they would cover {value} \
                 of the {space}, more than the densest packing",
                counts.large,
                counts.small
            ))
        }
        other => Ok(other?),
    }
}

pub(crate) fn set_block(e: &mut dyn Engine, counts: Counts) -> Result<(), Failure> {
    if e.head().config.dimension != 1 {
        return Err(fail!(
            WrongDimension,
            "the block state is a 1D state; this system is 2D (use a random state)"
        ));
    }
    Ok(e.set_state(&Init::Block { counts })?)
}

/// The explicit state of `shaketray_set_explicit`, checked.
///
/// # Safety
/// Each of `species` (`n` bytes), `positions` and `velocities` (`n * D` doubles each) is
/// NULL or valid for reads of that many elements during the call.
pub(crate) unsafe fn set_explicit(
    e: &mut dyn Engine,
    n: usize,
    species: *const u8,
    positions: *const f64,
    velocities: *const f64,
    step: u64,
) -> Result<(), Failure> {
    if n > e.capacity() {
        return Err(fail!(
            CapacityExceeded,
            "{n} particles given, but this system's capacity is {}",
            e.capacity()
        ));
    }
    let d = e.head().config.dimension as usize;
    // SAFETY: the caller's promise for the arrays: `species` NULL or `n` readable bytes,
    // `positions` and `velocities` NULL or `n * D` readable doubles each (n <= the
    // capacity, checked above, so `n * d` does not overflow).
    let (species, positions, velocities) = unsafe {
        (
            input_slice(species, n, "species")?,
            input_slice(positions, n * d, "positions")?,
            input_slice(velocities, n * d, "velocities")?,
        )
    };
    Ok(e.set_state(&Init::Explicit {
        species,
        positions,
        velocities,
        step,
    })?)
}

// ---------------------------------------------------------------------------------------
// Creating and releasing systems.

/// The bytes and alignment that `shaketray_init_in` needs for a system of `dimension`
/// (1 or 2) holding up to `capacity` particles. Capacity comes in fixed tiers (2D: 8192,
/// 262144; 1D: 4096, 262144): the smallest that fits is used, and the size is that of the
/// tier (in this version about 1.2 MB for 2D up to 8192 particles and 38 MB up to 262144;
/// 0.5 MB and 29 MB in 1D).
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_INVALID_ARGUMENT` (dimension) or `SHAKETRAY_STATUS_CAPACITY_EXCEEDED`
/// (more than `SHAKETRAY_MAX_PARTICLES`).
#[no_mangle]
pub unsafe extern "C" fn shaketray_system_size(
    dimension: u32,
    capacity: usize,
    size: *mut usize,
    align: *mut usize,
) -> shaketray_status {
    run_free(|| {
        check_out(size, "size")?;
        check_out(align, "align")?;
        let tier = tiers::pick_tier(dimension, capacity)?;
        // SAFETY: the *output* promise for `size` and `align`, which `check_out` found
        // non-NULL and aligned.
        unsafe {
            size.write(tier.layout.size());
            align.write(tier.layout.align());
        }
        Ok(())
    })
}

/// Allocate an empty system (no state yet: set one with `shaketray_set_*` or
/// `shaketray_snapshot_restore`) with the parameters `*params` (copied) and room for
/// `capacity` particles (rounded up to a tier, see `shaketray_system_size`; the memory is
/// zeroed pages, so a large tier costs only what is used). On success `*out` is a new
/// handle, owned by the caller, to be released with `shaketray_free`; on failure `*out` is
/// NULL and nothing is allocated.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_INVALID_PARAMS`, `SHAKETRAY_STATUS_CAPACITY_EXCEEDED` or
/// `SHAKETRAY_STATUS_OUT_OF_MEMORY`.
#[no_mangle]
pub unsafe extern "C" fn shaketray_new(
    params: *const shaketray_params,
    capacity: usize,
    out: *mut *mut shaketray_system,
) -> shaketray_status {
    // SAFETY: the *output* promise for `out` (written once `check_out` found it non-NULL and
    // aligned) and the *struct* promise for `params` (`read_params`'s contract).
    run_free(|| unsafe {
        check_out(out, "out")?;
        out.write(core::ptr::null_mut());
        let cfg = config_of(&read_params(params)?)?;
        let head = allocate(cfg, capacity)?;
        out.write(head as *mut shaketray_system);
        Ok(())
    })
}

/// Make an empty system (as `shaketray_new`) in caller memory, for callers without a
/// heap: `memory` must be `memory_size` bytes, at least the size and aligned to the
/// alignment that `shaketray_system_size(params->dimension, capacity, ...)` gives. The
/// library zeroes that much of it and never allocates. On success `*out` is the handle
/// (equal to `memory`), on failure NULL. The handle lives until `shaketray_free`, after
/// which the memory is the caller's again (and calls on the stale handle answer
/// `SHAKETRAY_STATUS_BAD_HANDLE` while the memory is unchanged). The memory must stay
/// valid and unmoved meanwhile.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_INVALID_PARAMS`, `SHAKETRAY_STATUS_CAPACITY_EXCEEDED`,
/// `SHAKETRAY_STATUS_BUFFER_TOO_SMALL` (`memory_size` too small) or
/// `SHAKETRAY_STATUS_INVALID_ARGUMENT` (`memory` misaligned).
#[no_mangle]
pub unsafe extern "C" fn shaketray_init_in(
    memory: *mut c_void,
    memory_size: usize,
    params: *const shaketray_params,
    capacity: usize,
    out: *mut *mut shaketray_system,
) -> shaketray_status {
    // SAFETY: the *output* promise for `out` (written once `check_out` found it non-NULL and
    // aligned), the *struct* promise for `params` (`read_params`'s contract) and the *array*
    // promise for `memory`: `memory_size` writable bytes, which (as documented) nothing else
    // uses until `shaketray_free`. `memory` is checked below to be non-NULL, aligned for the
    // tier and at least its size, so once zeroed it is what `tiers::place` needs.
    run_free(|| unsafe {
        check_out(out, "out")?;
        out.write(core::ptr::null_mut());
        if memory.is_null() {
            return Err(fail!(NullPointer, "memory is NULL"));
        }
        let cfg = config_of(&read_params(params)?)?;
        let tier = tiers::pick_tier(cfg.dimension, capacity)?;
        if (memory as usize) % tier.layout.align() != 0 {
            return Err(fail!(
                InvalidArgument,
                "memory = {memory:p} is not aligned to {} bytes",
                tier.layout.align()
            ));
        }
        if memory_size < tier.layout.size() {
            return Err(fail!(
                BufferTooSmall,
                "memory holds {memory_size} bytes, a system of {} particles in {}D needs {}",
                capacity,
                cfg.dimension,
                tier.layout.size()
            ));
        }
        let mem = memory as *mut u8;
        core::ptr::write_bytes(mem, 0, tier.layout.size());
        let head = tiers::place(tier, mem, false, cfg);
        out.write(head as *mut shaketray_system);
        Ok(())
    })
}

/// Release a system: free it if `shaketray_new` allocated it; for `shaketray_init_in`
/// the memory becomes the caller's again. NULL is ignored. Using `sys` afterwards is the
/// caller's error (for an allocated handle the library may not detect it).
///
/// Returns `SHAKETRAY_STATUS_OK` or `SHAKETRAY_STATUS_BAD_HANDLE` (nothing is done).
#[no_mangle]
pub unsafe extern "C" fn shaketray_free(sys: *mut shaketray_system) -> shaketray_status {
    if sys.is_null() {
        return Status::Ok;
    }
    // SAFETY: the *handle* promise for `sys`, which is `resolve`'s contract; `release` gets
    // only a handle that `resolve` accepted, and the caller uses it no more (documented).
    run_free(|| unsafe {
        let head = sys as *mut Head;
        tiers::resolve(head)?;
        tiers::release(head);
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------
// Setting a state.

/// Replace the state by the random state of area fractions (rho_L, rho_S) from `seed`
/// (2D only): uniform random positions relaxed until no pair overlaps by more than
/// `placement_tolerance` of its smaller diameter, at rest, step 0. The particles are
/// numbered in a row-major scan of the box, neighbours near in memory (read their species
/// with `shaketray_copy_species`). A refused argument (area fractions or counts out of
/// range, more particles than the capacity, more disc area than the densest packing)
/// changes nothing: the state before the call, and its meter, stay. A placement that fails
/// or a placed state whose first force evaluation fails leaves the system empty (not
/// ready): set a state again.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_WRONG_DIMENSION`,
/// `SHAKETRAY_STATUS_INVALID_ARGUMENT`, `SHAKETRAY_STATUS_CAPACITY_EXCEEDED`,
/// `SHAKETRAY_STATUS_PLACEMENT_FAILED` or `SHAKETRAY_STATUS_SIMULATION_FAILED` (the
/// first force evaluation of the placed state failed: forces that overflow, e.g. a tray
/// speed 2 pi A nu past the largest double).
#[no_mangle]
pub unsafe extern "C" fn shaketray_set_area_fractions(
    sys: *mut shaketray_system,
    rho_large: f64,
    rho_small: f64,
    seed: u64,
) -> shaketray_status {
    // SAFETY: the *handle* promise for `sys`, which is `run_on`'s contract.
    unsafe {
        run_on(sys, |e| {
            let counts = counts_for_area_fractions(&e.head().config, rho_large, rho_small)?;
            set_random(e, counts, seed, false)
        })
    }
}

/// Replace the state by a random state of `n_large` L and `n_small` S particles from
/// `seed` (1D or 2D; as `shaketray_set_area_fractions`; in 1D the L particles come
/// first). A refused argument changes nothing; a failed placement leaves the system
/// empty.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_CAPACITY_EXCEEDED`,
/// `SHAKETRAY_STATUS_PLACEMENT_FAILED` (also at once for counts that cannot fit: more
/// disc area than the densest packing, more diameter than the line) or
/// `SHAKETRAY_STATUS_SIMULATION_FAILED` (as for `shaketray_set_area_fractions`).
#[no_mangle]
pub unsafe extern "C" fn shaketray_set_random(
    sys: *mut shaketray_system,
    n_large: usize,
    n_small: usize,
    seed: u64,
) -> shaketray_status {
    // SAFETY: the *handle* promise for `sys`, which is `run_on`'s contract.
    unsafe { run_on(sys, |e| set_random(e, total(n_large, n_small)?, seed, true)) }
}

/// Replace the state by the 1D unmixed block (1D only): L centres one D_L apart from
/// x = 0, S particles spread evenly over the rest of the line, all at rest, step 0. A
/// refused argument (a 2D system, more particles than the capacity, a block that does not
/// fit) changes nothing; a block whose first force evaluation fails leaves the system
/// empty.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_WRONG_DIMENSION`,
/// `SHAKETRAY_STATUS_CAPACITY_EXCEEDED`, `SHAKETRAY_STATUS_PLACEMENT_FAILED` (the block
/// does not fit on the line) or `SHAKETRAY_STATUS_SIMULATION_FAILED` (the block's first
/// force evaluation failed: overlapping particles where the line is too long for the
/// fixed-point positions to separate them, or forces that overflow).
#[no_mangle]
pub unsafe extern "C" fn shaketray_set_block(
    sys: *mut shaketray_system,
    n_large: usize,
    n_small: usize,
) -> shaketray_status {
    // SAFETY: the *handle* promise for `sys`, which is `run_on`'s contract.
    unsafe { run_on(sys, |e| set_block(e, total(n_large, n_small)?)) }
}

/// Replace the state by `n` given particles (copied): `species[n]` codes
/// (`SHAKETRAY_SPECIES_LARGE` = 0, `SHAKETRAY_SPECIES_SMALL` = 1), `positions[n * D]` in
/// cm (particle-major: x0, y0, x1, y1, ... in 2D; any finite value, wrapped into [0, W)),
/// `velocities[n * D]` in cm/s, and the step count `step` (time is step * dt). The arrays
/// may be NULL when `n` is 0. A refused argument (a bad species code, a non-finite value,
/// more particles than the capacity) changes nothing; a state refused once loaded
/// (overlapping past the limit) leaves the system empty.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_CAPACITY_EXCEEDED`,
/// `SHAKETRAY_STATUS_INVALID_ARGUMENT` (a species code, a non-finite value, a misaligned
/// array) or `SHAKETRAY_STATUS_SIMULATION_FAILED` (the state overlaps past the limit).
#[no_mangle]
pub unsafe extern "C" fn shaketray_set_explicit(
    sys: *mut shaketray_system,
    n: usize,
    species: *const u8,
    positions: *const f64,
    velocities: *const f64,
    step: u64,
) -> shaketray_status {
    // SAFETY: the *handle* promise for `sys` (`run_on`'s contract) and the *array* promise
    // for `species` (`n` bytes), `positions` and `velocities` (`n * D` doubles each), which
    // is `set_explicit`'s.
    unsafe {
        run_on(sys, |e| {
            set_explicit(e, n, species, positions, velocities, step)
        })
    }
}

// ---------------------------------------------------------------------------------------
// Stepping and reading.

/// Advance `steps` time steps of dt (velocity Verlet). A 1D system samples its
/// agglutination meter after every step. On failure the system stops where it failed.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_NOT_READY` or
/// `SHAKETRAY_STATUS_SIMULATION_FAILED`.
#[no_mangle]
pub unsafe extern "C" fn shaketray_step(
    sys: *mut shaketray_system,
    steps: u64,
) -> shaketray_status {
    // SAFETY: the *handle* promise for `sys`, which is `run_on`'s contract.
    unsafe { run_on(sys, |e| Ok(e.step(steps)?)) }
}
