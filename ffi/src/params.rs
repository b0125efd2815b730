//! `shaketray_params` <-> the kernel's `Params` and `Settings`, and the parameter calls.

use super::*;

/// The validated kernel form of a params struct (read with [`read_params`]).
pub(crate) fn config_of(p: &shaketray_params) -> Result<Config, Failure> {
    if p.dimension != 1 && p.dimension != 2 {
        return Err(fail!(
            InvalidParams,
            "dimension = {}: shaketray simulates 1D and 2D systems",
            p.dimension
        ));
    }
    let species = |s: &shaketray_species_params| SpeciesParams {
        mass: s.mass,
        diameter: s.diameter,
        tray_friction: s.tray_friction,
    };
    let params = Params {
        box_size: p.box_size,
        dt: p.dt,
        stiffness: p.stiffness,
        amplitude: p.amplitude,
        frequency: p.frequency,
        species: [species(&p.species[0]), species(&p.species[1])],
        restitution: p.restitution,
    };
    params.validate()?;
    let settings = Settings {
        neighbour_skin: p.neighbour_skin,
        overlap_limit: p.overlap_limit,
        placement: PlacementOptions {
            tolerance_fraction: p.placement_tolerance,
            max_iterations: p.placement_max_iterations,
        },
        meter_start: p.meter_start,
        meter_end: p.meter_end,
    };
    // The kernel's one check of the settings, as every other route takes it.
    settings.validate(&params)?;
    Ok(Config {
        dimension: p.dimension,
        params,
        settings,
    })
}

/// The C form of a configuration.
pub(crate) fn params_of(c: &Config) -> shaketray_params {
    let species = |s: &SpeciesParams| shaketray_species_params {
        mass: s.mass,
        diameter: s.diameter,
        tray_friction: s.tray_friction,
    };
    let p = &c.params;
    shaketray_params {
        size: core::mem::size_of::<shaketray_params>() as u32,
        dimension: c.dimension,
        box_size: p.box_size,
        dt: p.dt,
        stiffness: p.stiffness,
        amplitude: p.amplitude,
        frequency: p.frequency,
        species: [species(&p.species[0]), species(&p.species[1])],
        restitution: p.restitution,
        meter_start: c.settings.meter_start,
        meter_end: c.settings.meter_end,
        neighbour_skin: c.settings.neighbour_skin,
        overlap_limit: c.settings.overlap_limit,
        placement_tolerance: c.settings.placement.tolerance_fraction,
        placement_max_iterations: c.settings.placement.max_iterations,
    }
}

/// The defaults of `shaketray_params_default` for `dimension` (those of 2D for any other
/// than 1; `config_of` refuses a dimension other than 1 or 2).
pub(crate) fn default_config(dimension: u32) -> Config {
    let params = if dimension == 1 {
        Params::paper_1d()
    } else {
        Params::paper_2d()
    };
    Config {
        dimension,
        params,
        settings: Settings::default(),
    }
}

/// The caller's params, its fields past `params->size` filled with the defaults of its
/// dimension (2D's for a dimension other than 1 or 2, which `config_of` refuses).
///
/// # Safety
/// `params` is NULL or points to at least `params->size` readable bytes.
pub(crate) unsafe fn read_params(
    params: *const shaketray_params,
) -> Result<shaketray_params, Failure> {
    let defaults = |p: *const shaketray_params| {
        // SAFETY: `read_struct` calls this only with its non-NULL, aligned `p` once it has
        // found `p->size` >= 8, so bytes 4..8, the u32 `dimension`, are the caller's,
        // readable and aligned.
        let dimension = unsafe { (p as *const u32).add(1).read() };
        params_of(&default_config(dimension))
    };
    // SAFETY: this function's contract is `read_struct`'s.
    unsafe { read_struct(params, "params", defaults) }
}

pub(crate) fn counts_for_area_fractions(
    cfg: &Config,
    rho_large: f64,
    rho_small: f64,
) -> Result<Counts, Failure> {
    if cfg.dimension != 2 {
        return Err(fail!(
            WrongDimension,
            "area fractions describe a 2D system; these params are 1D (give N_L and N_S)"
        ));
    }
    Ok(cfg.params.counts_for_area_fractions(rho_large, rho_small)?)
}

pub(crate) fn total(n_large: usize, n_small: usize) -> Result<Counts, Failure> {
    match n_large.checked_add(n_small) {
        Some(_) => Ok(Counts {
            large: n_large,
            small: n_small,
        }),
        None => Err(fail!(
            CapacityExceeded,
            "N_L = {n_large} and N_S = {n_small} overflow"
        )),
    }
}

// ---------------------------------------------------------------------------------------
// Parameters.

/// Fill `*out` with the paper's parameters (Table 1) for `dimension` 2 (W = 40 cm) or
/// 1 (the Fig. 5 line, W = 20 cm): dt = 1e-4 s, k = 1e4 dyn/cm, A = 10 cm, nu = 2 Hz;
/// L: m = 1 g, D = 1 cm, mu = 1 g/s; S: m = 0.025 g, D = 0.5 cm, mu = 1 g/s; e_LL = 0.2,
/// e_LS = 0.5, e_SS = 0.9; the 1D window [tau, T] = [100, 200] s; automatic neighbour
/// skin, overlap limit 0.9, placement tolerance 0.01 and 100000 iterations. Set
/// `out->size` first (`shaketray_params p = {.size = sizeof p};`); the fields within it are
/// written, the size is left as it is. Change any field afterwards. `*out` is caller
/// memory (no allocation).
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE` or `SHAKETRAY_STATUS_INVALID_ARGUMENT`
/// (dimension other than 1 or 2).
#[no_mangle]
pub unsafe extern "C" fn shaketray_params_default(
    dimension: u32,
    out: *mut shaketray_params,
) -> shaketray_status {
    // SAFETY: the *struct* promise for `out`: NULL or `out->size` readable and writable
    // bytes, the contract of `check_struct_out` and `write_struct`.
    run_free(|| unsafe {
        check_struct_out(out, "out")?;
        if dimension != 1 && dimension != 2 {
            return Err(fail!(
                InvalidArgument,
                "dimension = {dimension}: shaketray simulates 1D and 2D systems"
            ));
        }
        write_struct(out, "out", params_of(&default_config(dimension)))
    })
}

/// Check every field of `*params` as a system would, without creating one. The first
/// problem found is the status and the message (read it with
/// `shaketray_last_error(NULL, ...)`).
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER` or
/// `SHAKETRAY_STATUS_INVALID_PARAMS`.
#[no_mangle]
pub unsafe extern "C" fn shaketray_params_validate(
    params: *const shaketray_params,
) -> shaketray_status {
    // SAFETY: the *struct* promise for `params`, which is `read_params`'s contract.
    run_free(|| unsafe { config_of(&read_params(params)?).map(|_| ()) })
}

/// The particle counts of area fractions (rho_L, rho_S) in 2D: N = round(rho 4 W^2 /
/// (pi D^2)) per species (611 L + 2037 S for the paper's default (0.30, 0.25) at W = 40).
/// `n_large` and `n_small` receive them.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_INVALID_PARAMS`, `SHAKETRAY_STATUS_WRONG_DIMENSION` (1D params) or
/// `SHAKETRAY_STATUS_INVALID_ARGUMENT` (a fraction outside [0, 1), or a sum past the
/// densest packing).
#[no_mangle]
pub unsafe extern "C" fn shaketray_counts_for_area_fractions(
    params: *const shaketray_params,
    rho_large: f64,
    rho_small: f64,
    n_large: *mut usize,
    n_small: *mut usize,
) -> shaketray_status {
    // SAFETY: the *struct* promise for `params` (`read_params`'s contract) and the *output*
    // promise for `n_large` and `n_small`, written only once `check_out` found them
    // non-NULL and aligned.
    run_free(|| unsafe {
        check_out(n_large, "n_large")?;
        check_out(n_small, "n_small")?;
        let cfg = config_of(&read_params(params)?)?;
        let counts = counts_for_area_fractions(&cfg, rho_large, rho_small)?;
        n_large.write(counts.large);
        n_small.write(counts.small);
        Ok(())
    })
}
