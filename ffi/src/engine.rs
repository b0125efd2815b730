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
    AgglutinationMeter, Counters, Counts, Error, ExplicitState, Params, PlacementOptions,
    PlacementReport, Species, System,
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
    /// Allocated by `shaketray_new*` (freed by `shaketray_free`), or in caller memory.
    pub(crate) owned: bool,
    /// A panic was caught during a call on this handle; it refuses further calls.
    pub(crate) poisoned: bool,
    pub(crate) config: Config,
    pub(crate) placement: PlacementReport,
    /// Message of the last failed call on this handle.
    pub(crate) error: Message,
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

/// One capacity tier.
pub(crate) struct Tier {
    pub(crate) id: u32,
    pub(crate) dimension: u32,
    pub(crate) capacity: usize,
    pub(crate) layout: Layout,
}

/// Smallest first within each dimension.
pub(crate) const TIERS: [Tier; 4] = [
    Tier {
        id: 1,
        dimension: 2,
        capacity: Flat2::CAPACITY,
        layout: Layout::new::<Flat2>(),
    },
    Tier {
        id: 2,
        dimension: 2,
        capacity: Huge2::CAPACITY,
        layout: Layout::new::<Huge2>(),
    },
    Tier {
        id: 3,
        dimension: 1,
        capacity: Line1::CAPACITY,
        layout: Layout::new::<Line1>(),
    },
    Tier {
        id: 4,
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

fn tier_by_id(id: u32) -> Option<&'static Tier> {
    TIERS.iter().find(|t| t.id == id)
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
        tier: tier.id,
        owned,
        poisoned: false,
        config,
        placement: PlacementReport::default(),
        error: Message::new(),
    });
    match tier.id {
        1 => Flat2::place_meter(mem),
        2 => Huge2::place_meter(mem),
        3 => Line1::place_meter(mem),
        _ => Huge1::place_meter(mem),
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
    Ok(match (*head).tier {
        1 => &mut *(head as *mut Flat2),
        2 => &mut *(head as *mut Huge2),
        3 => &mut *(head as *mut Line1),
        4 => &mut *(head as *mut Huge1),
        t => {
            return Err(fail!(
                BadHandle,
                "sys = {head:p} is not a live shaketray handle (tier {t})"
            ))
        }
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
        if let Some(tier) = tier_by_id(tier) {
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
        let cfg = self.head.config;
        // The handle's own settings, the same at every call: they change no result, and
        // once set they are not set again (a new skin would drop the neighbour list of a
        // state that a refused call keeps).
        if cfg.skin > 0.0 && self.sys.neighbour_skin() != cfg.skin {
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

    fn step(&mut self, steps: u64) -> Result<(), Error> {
        // Zero steps too answer NotReady on a stopped system, as the kernel does.
        if !self.meter.samples_each_step() || !self.sys.is_ready() {
            return self.sys.step(steps);
        }
        for _ in 0..steps {
            self.sys.step(1)?;
            self.meter.sample(&self.sys)?;
        }
        Ok(())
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
        self.sys.order_parameter(m)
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
