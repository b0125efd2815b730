//! What a `shaketray_system *` points at: a [`Head`] followed by a kernel `System` of one
//! of a few fixed capacity tiers (and, in 1D, the handle's agglutination meter).
//!
//! A handle is one `#[repr(C)]` value `Handle<D, N, G, P, M>` whose first field is the
//! `Head`, so the opaque pointer is the address of the head and the head's `tier` says
//! which concrete type the whole value is. The kernel `System` is valid when zeroed, so a
//! handle is made by zeroing its memory (`alloc_zeroed` or the caller's memory) and
//! writing only the head and the meter: the 28 MB tier never passes through the stack.

use core::alloc::Layout;

use shaketray_kernel::{
    AgglutinationMeter, Counters, Counts, Error, ExplicitState, Params, PhaseTimes,
    PlacementOptions, PlacementReport, Species, Stopwatch, System,
};

use crate::message::{fail, Failure, Message};

/// `head.magic` of a live handle ("SHAKETRY" read as a little-endian u64 is not needed:
/// any value unlikely in random memory does).
pub(crate) const MAGIC: u64 = 0x5348_414b_4554_5259;
/// `head.magic` of a handle released by `shaketray_free` (only visible for handles in
/// caller memory; an allocated handle's memory is returned to the allocator).
pub(crate) const DEAD: u64 = 0x4445_4144_2d2d_4844;

/// Most L particles a 1D handle's agglutination meter holds (its reference offsets).
pub(crate) const METER_CAPACITY: usize = 4096;

/// The validated creation parameters, in kernel form, kept in the head.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Config {
    pub(crate) dimension: u32,
    pub(crate) params: Params,
    /// tau and T of the 1D meter's window, s.
    pub(crate) meter_start: f64,
    pub(crate) meter_end: f64,
    /// Neighbour skin, cm; 0 = the kernel's default.
    pub(crate) skin: f64,
    pub(crate) overlap_limit: f64,
    pub(crate) placement: PlacementOptions,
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
    pub(crate) phases: PhaseTimes,
    pub(crate) meter: f64,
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
pub(crate) struct Handle<const D: usize, const N: usize, const G: usize, const P: usize, M> {
    head: Head,
    meter: M,
    sys: System<D, N, G, P>,
}

// The tiers: the paper's grid (up to ~6,600 particles at W = 40) fits the small 2D tier
// (1.2 MB); the large tiers hold 262,144 particles (37 MB in 2D, 29 MB in 1D; zeroed
// pages cost nothing until touched). G = N (Phi needs 2 M^2 <= G: M <= 64 in the small
// 2D tier), P = 8 N (the kernel recommends 6 N; the margin only costs untouched pages).
type Flat2 = Handle<2, 8192, 8192, 65_536, NoMeter>;
type Huge2 = Handle<2, 262_144, 262_144, 2_097_152, NoMeter>;
type Line1 = Handle<1, 4096, 4096, 32_768, LineMeter>;
type Huge1 = Handle<1, 262_144, 262_144, 2_097_152, LineMeter>;

/// Largest particle count of any tier (both dimensions).
pub(crate) const MAX_PARTICLES: usize = 262_144;

/// The concrete handle types, one per capacity tier. The head stores the discriminant;
/// every dispatch matches all of them, so no tier can fall through to another's layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub(crate) enum TierId {
    Flat2 = 1,
    Huge2 = 2,
    Line1 = 3,
    Huge1 = 4,
}

/// The tier a head's stored `tier` names, if any (a corrupt head may hold anything).
fn tier_of(stored: u32) -> Option<&'static Tier> {
    TIERS.iter().find(|t| t.id as u32 == stored)
}

/// One capacity tier.
pub(crate) struct Tier {
    pub(crate) id: TierId,
    pub(crate) dimension: u32,
    pub(crate) capacity: usize,
    pub(crate) layout: Layout,
}

/// Smallest first within each dimension.
pub(crate) const TIERS: [Tier; 4] = [
    Tier {
        id: TierId::Flat2,
        dimension: 2,
        capacity: Flat2::CAPACITY,
        layout: Layout::new::<Flat2>(),
    },
    Tier {
        id: TierId::Huge2,
        dimension: 2,
        capacity: Huge2::CAPACITY,
        layout: Layout::new::<Huge2>(),
    },
    Tier {
        id: TierId::Line1,
        dimension: 1,
        capacity: Line1::CAPACITY,
        layout: Layout::new::<Line1>(),
    },
    Tier {
        id: TierId::Huge1,
        dimension: 1,
        capacity: Huge1::CAPACITY,
        layout: Layout::new::<Huge1>(),
    },
];

/// The smallest tier of `dimension` that holds `capacity` particles.
pub(crate) fn pick_tier(dimension: u32, capacity: usize) -> Result<&'static Tier, Failure> {
    if dimension != 1 && dimension != 2 {
        return Err(fail!(
            InvalidArgument,
            "dimension = {dimension}: shaketray simulates 1D and 2D systems"
        ));
    }
    TIERS
        .iter()
        .find(|t| t.dimension == dimension && t.capacity >= capacity)
        .ok_or_else(|| {
            fail!(
                CapacityExceeded,
                "{capacity} particles requested, but the largest {dimension}D system holds \
                 {MAX_PARTICLES}"
            )
        })
}

/// Write a fresh head and meter into zeroed memory of `tier.layout`.
///
/// # Safety
/// `mem` is valid for writes of `tier.layout.size()` bytes, aligned to
/// `tier.layout.align()`, and zeroed.
pub(crate) unsafe fn place(tier: &Tier, mem: *mut u8, owned: bool, config: Config) -> *mut Head {
    let head = mem as *mut Head;
    head.write(Head {
        magic: MAGIC,
        tier: tier.id as u32,
        owned,
        poisoned: false,
        config,
        placement: PlacementReport::default(),
        profile: Profile::default(),
        error: Message::new(),
    });
    match tier.id {
        TierId::Flat2 => Flat2::place_meter(mem),
        TierId::Huge2 => Huge2::place_meter(mem),
        TierId::Line1 => Line1::place_meter(mem),
        TierId::Huge1 => Huge1::place_meter(mem),
    }
    head
}

/// The live handle at `head`, or why it is not one.
///
/// # Safety
/// `head` is NULL or points to readable memory of at least a `Head` (a handle created by
/// this library and not yet freed, for the result to be `Ok`).
pub(crate) unsafe fn resolve<'a>(head: *mut Head) -> Result<&'a mut dyn Engine, Failure> {
    if head.is_null() {
        return Err(fail!(NullPointer, "sys is NULL"));
    }
    if (head as usize) % core::mem::align_of::<Head>() != 0 {
        return Err(fail!(
            BadHandle,
            "sys = {head:p} is not a shaketray handle (misaligned)"
        ));
    }
    match (*head).magic {
        MAGIC => {}
        DEAD => {
            return Err(fail!(
                BadHandle,
                "sys = {head:p} was released by shaketray_free"
            ))
        }
        _ => {
            return Err(fail!(
                BadHandle,
                "sys = {head:p} is not a live shaketray handle"
            ))
        }
    }
    let Some(tier) = tier_of((*head).tier) else {
        return Err(fail!(
            BadHandle,
            "sys = {head:p} is not a live shaketray handle (tier {})",
            (*head).tier
        ));
    };
    Ok(match tier.id {
        TierId::Flat2 => &mut *(head as *mut Flat2),
        TierId::Huge2 => &mut *(head as *mut Huge2),
        TierId::Line1 => &mut *(head as *mut Line1),
        TierId::Huge1 => &mut *(head as *mut Huge1),
    })
}

/// Release a live handle: mark it dead and, if the library allocated it, free it.
///
/// # Safety
/// `head` was accepted by [`resolve`] and is not used afterwards.
pub(crate) unsafe fn release(head: *mut Head) {
    let (owned, tier) = ((*head).owned, (*head).tier);
    (*head).magic = DEAD;
    if owned {
        if let Some(tier) = tier_of(tier) {
            // Every part of a handle is plain data: nothing to drop.
            std::alloc::dealloc(head as *mut u8, tier.layout);
        }
    }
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
        species: &'a [Species],
        positions: &'a [f64],
        velocities: &'a [f64],
        step: u64,
    },
}

/// The 1D meter's answer.
pub(crate) enum Reading {
    /// A 2D system has no meter.
    NotLine,
    /// No state yet (or the last one failed to load).
    NoState,
    /// Fewer than two L particles: x_ave^L is undefined.
    TooFew(usize),
    /// More L particles than the meter holds.
    TooMany(usize),
    /// The L particles are not numbered along the line: particle `.0` is out of order.
    LineOrder(usize),
    Meter {
        samples: u64,
        mean_spacing: Option<f64>,
        msd: Option<f64>,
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
    /// `out` is valid for `len() * D` writes of f64.
    unsafe fn write_positions(&self, out: *mut f64);
    /// # Safety
    /// `out` is valid for `len() * D` writes of f64.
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

impl<const D: usize, const N: usize, const G: usize, const P: usize, M: Meter<D>>
    Handle<D, N, G, P, M>
{
    const CAPACITY: usize = N;

    unsafe fn place_meter(mem: *mut u8) {
        let h = mem as *mut Self;
        core::ptr::addr_of_mut!((*h).meter).write(M::off());
    }
}

/// `flat` (a multiple of D values) as D-vectors.
fn as_points<const D: usize>(flat: &[f64]) -> &[[f64; D]] {
    debug_assert_eq!(flat.len() % D, 0);
    // SAFETY: [f64; D] has the size D * 8 and the alignment of f64; the slice covers
    // exactly the first len / D * D values of `flat`.
    unsafe { core::slice::from_raw_parts(flat.as_ptr() as *const [f64; D], flat.len() / D) }
}

impl<const D: usize, const N: usize, const G: usize, const P: usize, M: Meter<D>>
    Handle<D, N, G, P, M>
{
    /// Set the state as `Init` says, with the handle's settings, and start the meter.
    fn build_state(&mut self, init: &Init<'_>) -> Result<(), Error> {
        let cfg = self.head.config;
        // The handle's own settings, the same at every call: they change no result, and
        // once set they are not set again (a new skin would drop the neighbour list of a
        // state that a refused call keeps).
        if self.sys.neighbour_skin_setting() != cfg.skin {
            self.sys.set_neighbour_skin(cfg.skin)?;
        }
        if self.sys.overlap_limit() != cfg.overlap_limit {
            self.sys.set_overlap_limit(cfg.overlap_limit)?;
        }
        let placed = match *init {
            Init::Random { counts, seed } => self
                .sys
                .init_random(&cfg.params, counts, seed, &cfg.placement)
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

    /// The steps, timed by phase into the profile.
    fn step_timed(&mut self, steps: u64) -> Result<(), Error> {
        let Handle { head, meter, sys } = self;
        let Profile {
            phases,
            meter: meter_time,
            ..
        } = &mut head.profile;
        let mut clock = Stopwatch::start(now, phases);
        // Zero steps too answer NotReady on a stopped system, as the kernel does.
        if !meter.samples_each_step() || !sys.is_ready() {
            return sys.step_timed(steps, &mut clock);
        }
        // Refused before any step, as the kernel refuses it.
        if sys.step_count().checked_add(steps).is_none() {
            return sys.step_timed(steps, &mut clock);
        }
        for _ in 0..steps {
            sys.step_timed(1, &mut clock)?;
            let t = now();
            meter.sample(sys)?;
            *meter_time += now() - t;
        }
        Ok(())
    }
}

impl<const D: usize, const N: usize, const G: usize, const P: usize, M: Meter<D>> Engine
    for Handle<D, N, G, P, M>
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
        for i in 0..self.sys.len() {
            let x = self.sys.position(i);
            for (a, &v) in x.iter().enumerate() {
                out.add(i * D + a).write(v);
            }
        }
    }

    unsafe fn write_velocities(&self, out: *mut f64) {
        for (i, v) in self.sys.velocities().iter().enumerate() {
            for (a, &c) in v.iter().enumerate() {
                out.add(i * D + a).write(c);
            }
        }
    }

    fn species_codes(&self) -> &[u8] {
        self.sys.species_codes()
    }
    fn order_parameter(&mut self, m: usize) -> Result<f64, Error> {
        let started = now();
        let result = self.sys.order_parameter(m);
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

impl<const D: usize, const N: usize, const G: usize, const P: usize, M: Meter<D>>
    Handle<D, N, G, P, M>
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

/// The per-dimension observer sampled after every step.
pub(crate) trait Meter<const D: usize> {
    fn off() -> Self;
    /// Start over on a new state (and sample it if it lies in the window).
    fn start<const N: usize, const G: usize, const P: usize>(
        &mut self,
        sys: &System<D, N, G, P>,
        cfg: &Config,
    ) -> Result<(), Error>;
    fn samples_each_step(&self) -> bool;
    fn sample<const N: usize, const G: usize, const P: usize>(
        &mut self,
        sys: &System<D, N, G, P>,
    ) -> Result<(), Error>;
    fn reading(&self) -> Reading;
    /// Bytes of the saved state (0 when no meter runs).
    fn saved_size(&self) -> usize;
    fn save(&self, buf: &mut [u8]) -> Result<usize, Error>;
    /// Take over the saved state in `buf` if it continues `sys`; otherwise change nothing.
    fn restore<const N: usize, const G: usize, const P: usize>(
        &mut self,
        sys: &System<D, N, G, P>,
        buf: &[u8],
    ) -> Result<(), Failure>;
}

/// 2D: no meter.
pub(crate) struct NoMeter;

impl Meter<2> for NoMeter {
    fn off() -> Self {
        NoMeter
    }
    fn start<const N: usize, const G: usize, const P: usize>(
        &mut self,
        _: &System<2, N, G, P>,
        _: &Config,
    ) -> Result<(), Error> {
        Ok(())
    }
    fn samples_each_step(&self) -> bool {
        false
    }
    fn sample<const N: usize, const G: usize, const P: usize>(
        &mut self,
        _: &System<2, N, G, P>,
    ) -> Result<(), Error> {
        Ok(())
    }
    fn reading(&self) -> Reading {
        Reading::NotLine
    }
    fn saved_size(&self) -> usize {
        0
    }
    fn save(&self, _: &mut [u8]) -> Result<usize, Error> {
        Err(Error::WrongDimension { needs: 1, have: 2 })
    }
    fn restore<const N: usize, const G: usize, const P: usize>(
        &mut self,
        _: &System<2, N, G, P>,
        _: &[u8],
    ) -> Result<(), Failure> {
        Err(Error::WrongDimension { needs: 1, have: 2 }.into())
    }
}

/// 1D: the kernel's `AgglutinationMeter` over [tau, T], when the state allows one.
// The meter lives in the handle's memory; boxing it would allocate.
#[allow(clippy::large_enum_variant)]
pub(crate) enum LineMeter {
    Off,
    TooFew(usize),
    TooMany(usize),
    /// An explicit state whose L particles are out of line order (particle `.0`).
    LineOrder(usize),
    On(AgglutinationMeter<METER_CAPACITY>),
}

impl Meter<1> for LineMeter {
    fn off() -> Self {
        LineMeter::Off
    }

    fn start<const N: usize, const G: usize, const P: usize>(
        &mut self,
        sys: &System<1, N, G, P>,
        cfg: &Config,
    ) -> Result<(), Error> {
        let large = sys.counts().large;
        *self = if large < 2 {
            LineMeter::TooFew(large)
        } else if large > METER_CAPACITY {
            LineMeter::TooMany(large)
        } else if let Err(Error::LineOrder { index }) = sys.large_spacing() {
            // x_ave^L (Eq. 8) is not defined for it; the state itself steps as any other.
            LineMeter::LineOrder(index)
        } else {
            LineMeter::On(AgglutinationMeter::new(
                cfg.meter_start,
                cfg.meter_end,
                sys.params().dt,
            )?)
        };
        self.sample(sys)
    }

    fn samples_each_step(&self) -> bool {
        matches!(self, LineMeter::On(_))
    }

    fn sample<const N: usize, const G: usize, const P: usize>(
        &mut self,
        sys: &System<1, N, G, P>,
    ) -> Result<(), Error> {
        match self {
            LineMeter::On(m) => m.sample(sys),
            _ => Ok(()),
        }
    }

    fn reading(&self) -> Reading {
        match self {
            LineMeter::Off => Reading::NoState,
            LineMeter::TooFew(n) => Reading::TooFew(*n),
            LineMeter::TooMany(n) => Reading::TooMany(*n),
            LineMeter::LineOrder(i) => Reading::LineOrder(*i),
            LineMeter::On(m) => Reading::Meter {
                samples: m.samples(),
                mean_spacing: m.mean_spacing(),
                msd: m.msd(),
            },
        }
    }

    fn saved_size(&self) -> usize {
        match self {
            LineMeter::On(m) => m.encoded_size(),
            _ => 0,
        }
    }

    fn save(&self, buf: &mut [u8]) -> Result<usize, Error> {
        match self {
            LineMeter::On(m) => m.encode(buf),
            _ => Err(Error::NotReady),
        }
    }

    fn restore<const N: usize, const G: usize, const P: usize>(
        &mut self,
        sys: &System<1, N, G, P>,
        buf: &[u8],
    ) -> Result<(), Failure> {
        let LineMeter::On(now) = self else {
            return Err(Error::NotReady.into());
        };
        let saved = AgglutinationMeter::<METER_CAPACITY>::decode(buf)?;
        if saved.window_steps() != now.window_steps() {
            let ((a, b), (c, d)) = (saved.window_steps(), now.window_steps());
            return Err(fail!(
                SnapshotIncompatible,
                "the saved meter's window is steps {a}..={b}, this system's {c}..={d} \
                 (another tau, T or dt)"
            ));
        }
        saved.check_continues(sys)?;
        *now = saved;
        Ok(())
    }
}
