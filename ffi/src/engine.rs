//! What a `shaketray_system *` points at: a [`Head`] followed by a kernel `System` of one
//! of a few fixed capacity tiers (and, in 1D, the handle's agglutination meter).
//!
//! A handle is one `#[repr(C)]` value `Handle<D, N, G, P, M, S>` whose first field is the
//! `Head`, so the opaque pointer is the address of the head and the head's `tier` says
//! which concrete type the whole value is. The kernel `System` is valid when zeroed, so a
//! handle is made by zeroing its memory (`alloc_zeroed` or the caller's memory) and
//! writing only the head and the meter: the 28 MB tier never passes through the stack.

use core::alloc::Layout;

use shaketray_kernel::tiers::{FLAT_2D, HUGE_1D, HUGE_2D, LINE_1D};
use shaketray_kernel::{
    AgglutinationMeter, Clock, Counters, Counts, Error, ExplicitState, Params, PhaseTimes,
    PlacementReport, Settings, Stopwatch, System, Tier,
};

use crate::message::{fail, Failure, Message};

/// `head.magic` of a live handle ("SHAKETRY" read as a little-endian u64 is not needed:
/// any value unlikely in random memory does).
pub(crate) const MAGIC: u64 = 0x5348_414b_4554_5259;
/// `head.magic` of a handle released by `shaketray_free` (only visible for handles in
/// caller memory; an allocated handle's memory is returned to the allocator).
pub(crate) const DEAD: u64 = 0x4445_4144_2d2d_4844;

/// Most L particles a 1D handle's agglutination meter holds (its reference offsets).
pub(crate) use shaketray_kernel::tiers::METER_CAPACITY;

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

// The kernel's capacity tiers (`shaketray_kernel::tiers`, which the CLI uses too), each
// with the handle's head and, in 1D, its meter.
type Flat2 = Handle<
    2,
    { FLAT_2D.particles },
    { FLAT_2D.cells },
    { FLAT_2D.pairs },
    NoMeter,
    { FLAT_2D.cells },
>;
type Huge2 = Handle<
    2,
    { HUGE_2D.particles },
    { HUGE_2D.cells },
    { HUGE_2D.pairs },
    NoMeter,
    { HUGE_2D.cells },
>;
type Line1 = Handle<1, { LINE_1D.particles }, { LINE_1D.cells }, { LINE_1D.pairs }, LineMeter, 0>;
type Huge1 = Handle<1, { HUGE_1D.particles }, { HUGE_1D.cells }, { HUGE_1D.pairs }, LineMeter, 0>;

pub(crate) use shaketray_kernel::tiers::MAX_PARTICLES;

/// `$body` with `$H` the handle type of `$tier`: the one place that pairs each tier with
/// its type, which the table, the placement and the dispatch below all go through.
macro_rules! for_tier {
    ($tier:expr, $H:ident => $body:expr) => {
        match $tier {
            Tier::Flat2D => {
                type $H = Flat2;
                $body
            }
            Tier::Huge2D => {
                type $H = Huge2;
                $body
            }
            Tier::Line1D => {
                type $H = Line1;
                $body
            }
            Tier::Huge1D => {
                type $H = Huge1;
                $body
            }
        }
    };
}

/// The tier a head's stored `tier` names, if any (a corrupt head may hold anything).
fn tier_of(stored: u32) -> Option<&'static TierLayout> {
    TIERS.iter().find(|t| t.tier as u32 == stored)
}

/// One capacity tier and the memory of its handle.
pub(crate) struct TierLayout {
    pub(crate) tier: Tier,
    pub(crate) layout: Layout,
}

/// The memory of a handle of `tier`.
const fn tier_layout(tier: Tier) -> TierLayout {
    TierLayout {
        tier,
        layout: for_tier!(tier, H => Layout::new::<H>()),
    }
}

/// In the order of `Tier::ALL` (the smallest first within each dimension).
pub(crate) const TIERS: [TierLayout; 4] = {
    let [a, b, c, d] = Tier::ALL;
    [
        tier_layout(a),
        tier_layout(b),
        tier_layout(c),
        tier_layout(d),
    ]
};

/// The smallest tier of `dimension` that holds `capacity` particles.
pub(crate) fn pick_tier(dimension: u32, capacity: usize) -> Result<&'static TierLayout, Failure> {
    if dimension != 1 && dimension != 2 {
        return Err(fail!(
            InvalidArgument,
            "dimension = {dimension}: shaketray simulates 1D and 2D systems"
        ));
    }
    Tier::smallest(dimension as usize, capacity)
        .and_then(|tier| TIERS.iter().find(|t| t.tier == tier))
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
pub(crate) unsafe fn place(
    tier: &TierLayout,
    mem: *mut u8,
    owned: bool,
    config: Config,
) -> *mut Head {
    let head = mem as *mut Head;
    // SAFETY: the head is the first field of the #[repr(C)] handle, at offset 0, and the
    // handle type `H` that `for_tier!` pairs with `tier.tier` is the one whose layout
    // `tier.layout` is; so `mem` (writable and aligned for that layout, the caller's
    // promise) is writable and aligned for both the head and `H`.
    unsafe {
        head.write(Head {
            magic: MAGIC,
            tier: tier.tier as u32,
            owned,
            poisoned: false,
            config,
            placement: PlacementReport::default(),
            profile: Profile::default(),
            error: Message::new(),
        });
        for_tier!(tier.tier, H => H::place_meter(mem));
    }
    head
}

/// The live handle at `head`, or why it is not one.
///
/// # Safety
/// `head` is NULL or points to readable memory of at least a `Head` (a handle created by
/// this library and not yet freed, for the result to be `Ok`), and nothing else uses the
/// handle while the returned reference lives.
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
    // SAFETY: `head` is non-NULL and aligned (checked above) and, by the caller's promise,
    // readable as a `Head`; only its u64 and u32 fields are read, for which any bits are a
    // value, so memory that is not a handle is refused below, not misread.
    let (magic, stored) = unsafe { ((*head).magic, (*head).tier) };
    match magic {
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
    let Some(tier) = tier_of(stored) else {
        return Err(fail!(
            BadHandle,
            "sys = {head:p} is not a live shaketray handle (tier {stored})"
        ));
    };
    // SAFETY: a live magic and a known tier: by the caller's promise this is a handle that
    // `place` made and `shaketray_free` has not released, so the memory is a whole `H`, the
    // type `for_tier!` pairs with the tier `place` stored; the caller also promises that
    // nothing else uses the handle while the returned reference lives.
    Ok(for_tier!(tier.tier, H => unsafe { &mut *(head as *mut H) } as &mut dyn Engine))
}

/// Release a live handle: mark it dead and, if the library allocated it, free it.
///
/// # Safety
/// `head` was accepted by [`resolve`] and is not used afterwards.
pub(crate) unsafe fn release(head: *mut Head) {
    // SAFETY: `resolve` accepted `head`: a live handle, whose head is valid to read and
    // write (the caller's promise).
    let (owned, tier) = unsafe {
        let fields = ((*head).owned, (*head).tier);
        (*head).magic = DEAD;
        fields
    };
    if owned {
        if let Some(tier) = tier_of(tier) {
            // Every part of a handle is plain data: nothing to drop.
            // SAFETY: `owned` is set only by `lifecycle::allocate`, which got `head` from
            // `alloc_zeroed(tier.layout)` for the tier it stored, so this is that
            // allocation with its layout; the caller uses `head` no more.
            unsafe { std::alloc::dealloc(head as *mut u8, tier.layout) };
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
        species: &'a [u8],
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
    unsafe fn place_meter(mem: *mut u8) {
        let h = mem as *mut Self;
        // SAFETY: `mem` is writable and aligned for a `Self` (the caller's promise), so
        // for its `meter` field; `addr_of_mut!` makes no reference to the rest, which may
        // still be only zeroed bytes.
        unsafe { core::ptr::addr_of_mut!((*h).meter).write(M::off()) };
    }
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

/// The per-dimension observer sampled after every step.
pub(crate) trait Meter<const D: usize> {
    fn off() -> Self;
    /// Start over on a new state (and sample it if it lies in the window).
    fn start<const N: usize, const G: usize, const P: usize>(
        &mut self,
        sys: &System<D, N, G, P>,
        cfg: &Config,
    ) -> Result<(), Error>;
    /// Step `sys`, sampling the meter after every step when it runs.
    fn step<const N: usize, const G: usize, const P: usize, C: Clock>(
        &mut self,
        sys: &mut System<D, N, G, P>,
        steps: u64,
        clock: &mut C,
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
    fn step<const N: usize, const G: usize, const P: usize, C: Clock>(
        &mut self,
        sys: &mut System<2, N, G, P>,
        steps: u64,
        clock: &mut C,
    ) -> Result<(), Error> {
        sys.step_timed(steps, clock)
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
                cfg.settings.meter_start,
                cfg.settings.meter_end,
                sys.params().dt,
            )?)
        };
        // The initial state, if it lies in the window.
        match self {
            LineMeter::On(m) => m.sample(sys),
            _ => Ok(()),
        }
    }

    fn step<const N: usize, const G: usize, const P: usize, C: Clock>(
        &mut self,
        sys: &mut System<1, N, G, P>,
        steps: u64,
        clock: &mut C,
    ) -> Result<(), Error> {
        match self {
            LineMeter::On(m) => sys.step_with_meter(steps, m, clock),
            _ => sys.step_timed(steps, clock),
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
