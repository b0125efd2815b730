//! The capacity tiers of a handle: the `Handle` type of each of the kernel's tiers
//! (`shaketray_kernel::tiers`, which the CLI uses too), the memory it takes, and a
//! handle's life in that memory: placed into zeroed memory, resolved from a
//! `shaketray_system *`, released.

use core::alloc::Layout;

use shaketray_kernel::tiers::{FLAT_2D, HUGE_1D, HUGE_2D, LINE_1D};
use shaketray_kernel::{PlacementReport, Tier};

use crate::engine::{Config, Engine, Handle, Head, Profile};
use crate::message::{fail, Failure, Message};
use crate::meter::{LineMeter, NoMeter};

/// `head.magic` of a live handle ("SHAKETRY" read as a little-endian u64 is not needed:
/// any value unlikely in random memory does).
pub(crate) const MAGIC: u64 = 0x5348_414b_4554_5259;
/// `head.magic` of a handle released by `shaketray_free` (only visible for handles in
/// caller memory; an allocated handle's memory is returned to the allocator).
pub(crate) const DEAD: u64 = 0x4445_4144_2d2d_4844;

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
