//! What a `shaketray_system *` points at: a [`Head`] followed by a kernel `System` of one
//! of a few fixed capacity tiers (and, in 1D, the handle's agglutination meter).
//!
//! A handle is one `#[repr(C)]` value `Handle<D, N, G, P, M, S>` whose first field is the
//! `Head`, so the opaque pointer is the address of the head and the head's `tier` says
//! which concrete type the whole value is. The kernel `System` is valid when zeroed, so a
//! handle is made by zeroing its memory (`alloc_zeroed` or the caller's memory) and
//! writing only the head and the meter: the 28 MB tier never passes through the stack.
//!
//! Here: the head, the handle and [`Engine`], what the ABI does with a handle of any
//! tier. [`crate::tiers`] pairs each tier with its handle type and places, resolves and
//! releases handles; [`crate::meter`] is the per-dimension meter.

use shaketray_kernel::{
    Counters, Counts, Error, ExplicitState, Params, PhaseTimes, PlacementReport, Settings,
    Stopwatch, System,
};

use crate::message::{Failure, Message};
use crate::meter::{Meter, Reading};

/// The validated creation parameters, in kernel form, kept in the head.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Config {
    pub(crate) dimension: u32,
    pub(crate) params: Params,
    /// The skin, overlap limit, placement options and 1D window (kernel `Settings`).
    pub(crate) settings: Settings,
}

/// The part of every handle that does not depend on its tier.
#[repr(C)]
pub(crate) struct Head {
    pub(crate) magic: u64,
    pub(crate) tier: u32,
    /// Allocated by `shaketray_new` (freed by `shaketray_free`), or in caller memory.
    pub(crate) owned: bool,
    /// A panic was caught during a call on this handle; it refuses further calls.
    pub(crate) poisoned: bool,
    pub(crate) config: Config,
    pub(crate) placement: PlacementReport,
    /// Where the time went since the state was set (`shaketray_get_profile`).
    pub(crate) profile: Profile,
    /// Message of the last failed call on this handle.
    pub(crate) error: Message,
}

/// The handle's timing, in seconds (see `shaketray_profile`).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Profile {
    pub(crate) steps: u64,
    pub(crate) step: f64,
    /// The kernel's phases; `sampling` is the 1D meter's.
    pub(crate) phases: PhaseTimes,
    pub(crate) order_parameter_calls: u64,
    pub(crate) order_parameter: f64,
    pub(crate) placement: f64,
}

/// Seconds on a monotonic clock, from the first call. On wasm32-unknown-unknown, where
/// `std::time::Instant::now` panics (no clock), always 0: every time reads 0 there.
#[cfg(not(all(target_arch = "wasm32", target_os = "unknown")))]
pub(crate) fn now() -> f64 {
    static EPOCH: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
    EPOCH
        .get_or_init(std::time::Instant::now)
        .elapsed()
        .as_secs_f64()
}

/// Seconds on a monotonic clock: none on wasm32-unknown-unknown, so always 0.
#[cfg(all(target_arch = "wasm32", target_os = "unknown"))]
pub(crate) fn now() -> f64 {
    0.0
}

/// A handle of one concrete tier.
#[repr(C)]
pub(crate) struct Handle<
    const D: usize,
    const N: usize,
    const G: usize,
    const P: usize,
    M,
    const S: usize,
> {
    head: Head,
    meter: M,
    /// The order parameter's scratch (2D: one word per cell of capacity, so M^2 <= G / 2
    /// as before; 1D: none). Its contents do not matter between calls.
    phi_scratch: [u32; S],
    sys: System<D, N, G, P>,
}

/// How a new state is made.
pub(crate) enum Init<'a> {
    Random {
        counts: Counts,
        seed: u64,
    },
    Block {
        counts: Counts,
    },
    /// Positions and velocities are flat, particle-major, `D` values per particle.
    Explicit {
        species: &'a [u8],
        positions: &'a [f64],
        velocities: &'a [f64],
        step: u64,
    },
}

/// Everything the ABI does with a handle, whatever its tier.
pub(crate) trait Engine {
    fn head(&self) -> &Head;
    fn head_mut(&mut self) -> &mut Head;
    fn capacity(&self) -> usize;
    fn set_state(&mut self, init: &Init<'_>) -> Result<(), Error>;
    fn step(&mut self, steps: u64) -> Result<(), Error>;
    fn counts(&self) -> Counts;
    fn len(&self) -> usize;
    fn step_count(&self) -> u64;
    fn time(&self) -> f64;
    fn is_ready(&self) -> bool;
    fn counters(&self) -> Counters;
    /// # Safety
    /// `out` is aligned and valid for `len() * D` writes of f64.
    unsafe fn write_positions(&self, out: *mut f64);
    /// # Safety
    /// `out` is aligned and valid for `len() * D` writes of f64.
    unsafe fn write_velocities(&self, out: *mut f64);
    fn species_codes(&self) -> &[u8];
    fn order_parameter(&mut self, m: usize) -> Result<f64, Error>;
    fn large_spacing(&self) -> Result<f64, Error>;
    fn reading(&self) -> Reading;
    fn state_hash(&self) -> u64;
    fn snapshot_size(&self) -> usize;
    fn write_snapshot(&self, buf: &mut [u8]) -> Result<usize, Error>;
    fn restore_snapshot(&mut self, buf: &[u8]) -> Result<(), Error>;
    /// Bytes of the running 1D meter's saved state (0 when no meter runs).
    fn meter_size(&self) -> usize;
    fn write_meter(&self, buf: &mut [u8]) -> Result<usize, Error>;
    /// Replace the running meter by a saved one that continues this state.
    fn restore_meter(&mut self, buf: &[u8]) -> Result<(), Failure>;
}

/// `flat` (a multiple of D values) as D-vectors.
fn as_points<const D: usize>(flat: &[f64]) -> &[[f64; D]] {
    debug_assert_eq!(flat.len() % D, 0);
    // SAFETY: [f64; D] has the size D * 8 and the alignment of f64; the slice covers
    // exactly the first len / D * D values of `flat`.
    unsafe { core::slice::from_raw_parts(flat.as_ptr() as *const [f64; D], flat.len() / D) }
}

impl<
        const D: usize,
        const N: usize,
        const G: usize,
        const P: usize,
        M: Meter<D>,
        const S: usize,
    > Handle<D, N, G, P, M, S>
{
    /// Write the meter of a fresh handle (off) into `mem`.
    ///
    /// # Safety
    /// `mem` is aligned and valid for writes of a `Self`.
    pub(crate) unsafe fn place_meter(mem: *mut u8) {
        let h = mem as *mut Self;
        // SAFETY: `mem` is writable and aligned for a `Self` (the caller's promise), so
        // for its `meter` field; `addr_of_mut!` makes no reference to the rest, which may
        // still be only zeroed bytes.
        unsafe { core::ptr::addr_of_mut!((*h).meter).write(M::off()) };
    }

    /// Set the state as `Init` says, with the handle's settings, and start the meter.
    fn build_state(&mut self, init: &Init<'_>) -> Result<(), Error> {
        let cfg = self.head.config;
        // The handle's own settings, the same at every call: they change no result, and
        // once set they are not set again (a new skin would drop the neighbour list of a
        // state that a refused call keeps).
        let settings = cfg.settings;
        if self.sys.neighbour_skin_setting() != settings.neighbour_skin {
            self.sys.set_neighbour_skin(settings.neighbour_skin)?;
        }
        if self.sys.overlap_limit() != settings.overlap_limit {
            self.sys.set_overlap_limit(settings.overlap_limit)?;
        }
        let placed = match *init {
            Init::Random { counts, seed } => self
                .sys
                .init_random(&cfg.params, counts, seed, &settings.placement)
                .map(Some),
            Init::Block { counts } => self.sys.init_block(&cfg.params, counts).map(|()| None),
            Init::Explicit {
                species,
                positions,
                velocities,
                step,
            } => {
                let state = ExplicitState {
                    species,
                    positions: as_points::<D>(positions),
                    velocities: as_points::<D>(velocities),
                    step,
                };
                self.sys.init_explicit(&cfg.params, &state).map(|()| None)
            }
        };
        match placed {
            Ok(report) => self.head.placement = report.unwrap_or_default(),
            Err(e) => {
                // A refused argument changes nothing: the state, its meter and its
                // placement report stay. A state that failed while being built leaves the
                // system empty, and nothing of the old state is kept.
                if !self.sys.is_ready() {
                    self.meter = M::off();
                    self.head.placement = PlacementReport::default();
                }
                return Err(e);
            }
        }
        self.meter = M::off();
        self.meter.start(&self.sys, &cfg)
    }

    /// If the state `changed`, a new profile holding the time its setting took (from
    /// `started`); otherwise (a refused argument) the old state's profile stays.
    fn restart_profile(&mut self, started: f64, changed: bool) {
        if changed {
            self.head.profile = Profile {
                placement: now() - started,
                ..Profile::default()
            };
        }
    }

    /// The steps (with the 1D meter, the kernel's 1D driver), timed by phase into the
    /// profile.
    fn step_timed(&mut self, steps: u64) -> Result<(), Error> {
        let Handle {
            head, meter, sys, ..
        } = self;
        let mut clock = Stopwatch::start(now, &mut head.profile.phases);
        meter.step(sys, steps, &mut clock)
    }
}

impl<
        const D: usize,
        const N: usize,
        const G: usize,
        const P: usize,
        M: Meter<D>,
        const S: usize,
    > Engine for Handle<D, N, G, P, M, S>
{
    fn head(&self) -> &Head {
        &self.head
    }
    fn head_mut(&mut self) -> &mut Head {
        &mut self.head
    }
    fn capacity(&self) -> usize {
        N
    }

    fn set_state(&mut self, init: &Init<'_>) -> Result<(), Error> {
        let started = now();
        let result = self.build_state(init);
        // As the meter: a refused argument keeps the old state, and its profile.
        let changed = result.is_ok() || !self.sys.is_ready();
        self.restart_profile(started, changed);
        result
    }

    fn step(&mut self, steps: u64) -> Result<(), Error> {
        let started = now();
        let from = self.sys.step_count();
        let result = self.step_timed(steps);
        let profile = &mut self.head.profile;
        profile.steps += self.sys.step_count().wrapping_sub(from);
        profile.step += now() - started;
        result
    }

    fn counts(&self) -> Counts {
        self.sys.counts()
    }

    fn len(&self) -> usize {
        self.sys.len()
    }
    fn step_count(&self) -> u64 {
        self.sys.step_count()
    }
    fn time(&self) -> f64 {
        self.sys.time()
    }
    fn is_ready(&self) -> bool {
        self.sys.is_ready()
    }
    fn counters(&self) -> Counters {
        self.sys.counters()
    }

    unsafe fn write_positions(&self, out: *mut f64) {
        for (i, x) in (0..self.sys.len())
            .map_while(|i| self.sys.position(i))
            .enumerate()
        {
            for (a, &v) in x.iter().enumerate() {
                // SAFETY: i < len() and a < D, so i * D + a < len() * D, within the
                // aligned, writable doubles the caller promises.
                unsafe { out.add(i * D + a).write(v) };
            }
        }
    }

    unsafe fn write_velocities(&self, out: *mut f64) {
        // `velocities()` holds len() particles.
        for (i, v) in self.sys.velocities().iter().enumerate() {
            for (a, &c) in v.iter().enumerate() {
                // SAFETY: i < len() and a < D, so i * D + a < len() * D, within the
                // aligned, writable doubles the caller promises.
                unsafe { out.add(i * D + a).write(c) };
            }
        }
    }

    fn species_codes(&self) -> &[u8] {
        self.sys.species_codes()
    }
    fn order_parameter(&mut self, m: usize) -> Result<f64, Error> {
        let started = now();
        // M beyond the scratch is the cell capacity's limit, as the C ABI documents it.
        let cells = m.saturating_mul(m).saturating_mul(2);
        let result = if D == 2 && m > 0 && cells > S {
            Err(Error::GridCapacityExceeded {
                requested: cells,
                capacity: S,
            })
        } else {
            self.sys.order_parameter(m, &mut self.phi_scratch)
        };
        let profile = &mut self.head.profile;
        profile.order_parameter_calls += 1;
        profile.order_parameter += now() - started;
        result
    }
    fn large_spacing(&self) -> Result<f64, Error> {
        self.sys.large_spacing()
    }
    fn reading(&self) -> Reading {
        self.meter.reading()
    }
    fn state_hash(&self) -> u64 {
        self.sys.state_hash()
    }
    fn snapshot_size(&self) -> usize {
        self.sys.snapshot_size()
    }
    fn write_snapshot(&self, buf: &mut [u8]) -> Result<usize, Error> {
        self.sys.write_snapshot(buf)
    }

    fn restore_snapshot(&mut self, buf: &[u8]) -> Result<(), Error> {
        let started = now();
        let result = self.restore_state(buf);
        let changed = !matches!(result, Err(Error::Snapshot(_)));
        self.restart_profile(started, changed);
        result
    }

    fn meter_size(&self) -> usize {
        self.meter.saved_size()
    }
    fn write_meter(&self, buf: &mut [u8]) -> Result<usize, Error> {
        self.meter.save(buf)
    }
    fn restore_meter(&mut self, buf: &[u8]) -> Result<(), Failure> {
        self.meter.restore(&self.sys, buf)
    }
}

impl<
        const D: usize,
        const N: usize,
        const G: usize,
        const P: usize,
        M: Meter<D>,
        const S: usize,
    > Handle<D, N, G, P, M, S>
{
    /// Restore the snapshot in `buf` and start the meter on it.
    fn restore_state(&mut self, buf: &[u8]) -> Result<(), Error> {
        match self.sys.restore_snapshot(buf) {
            Ok(()) => {}
            Err(e) => {
                // A refused snapshot changes nothing (the meter of a system stopped by a
                // failed step included); one that failed while loading (Crowded) left the
                // system empty.
                if !matches!(e, Error::Snapshot(_)) {
                    self.meter = M::off();
                }
                return Err(e);
            }
        }
        // The snapshot carries the physical parameters; the meter window and the
        // placement options stay those of the handle.
        self.head.config.params = *self.sys.params();
        self.head.placement = PlacementReport::default();
        self.meter = M::off();
        let cfg = self.head.config;
        self.meter.start(&self.sys, &cfg)
    }
}
