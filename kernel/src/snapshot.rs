//! Snapshots: the whole state in a caller buffer, restored bit-exactly.
//!
//! Format version 1, all integers and f64 bit patterns little-endian:
//!
//! | offset | size | content |
//! |---|---|---|
//! | 0 | 8 | magic `SHAKETRY` |
//! | 8 | 4 | format version (u32, 1) |
//! | 12 | 4 | dimension D (u32) |
//! | 16 | 8 | capacity N of the writing system (u64, informational) |
//! | 24 | 8 | particle count n (u64) |
//! | 32 | 8 | step count (u64) |
//! | 40 | 112 | the 14 parameters, in the order of the state hash (f64) |
//! | 152 | 8 | neighbour skin, cm, in (0, (W/2 - D_max)/2] (f64; affects speed only) |
//! | 160 | 8 | overlap limit, a fraction of the contact distance in (0, 1) (f64; a safety check) |
//! | 168 | n | species codes (u8: 0 = L, 1 = S) |
//! | 168 + n | 8 D n | fixed-point coordinates, particle-major (u64) |
//! | ... | 8 D n | velocities (f64) |
//! | ... | 8 D n | carried forces (f64) |
//! | end - 8 | 8 | FNV-1a 64 of every byte before it (u64) |
//!
//! A restore checks everything (length, magic, version, dimension, capacity, checksum,
//! parameters, species codes, finite velocities and forces) before it writes anything, so a
//! refused snapshot leaves the system as it was. The one exception is [`Error::Crowded`]:
//! the particles in contact overflow this system's pair capacity P, which shows only once
//! the state is loaded; the system is then left empty and not ready.

use crate::error::{Error, SnapshotError};
use crate::hash::Fnv1a;
use crate::params::{Params, SpeciesParams};
use crate::system::{flush_tiny, params_words, System};

pub const MAGIC: &[u8; 8] = b"SHAKETRY";
pub const FORMAT_VERSION: u32 = 1;
const HEADER: usize = 168;

/// Bytes of a snapshot of `n` particles in `d` dimensions.
pub const fn snapshot_size(d: usize, n: usize) -> usize {
    HEADER + n * (1 + 24 * d) + 8
}

/// Writes little-endian fields one after another (also used for the 1D meter's state).
pub(crate) struct Writer<'a> {
    pub(crate) buf: &'a mut [u8],
    pub(crate) at: usize,
}

impl Writer<'_> {
    pub(crate) fn put(&mut self, bytes: &[u8]) {
        self.buf[self.at..self.at + bytes.len()].copy_from_slice(bytes);
        self.at += bytes.len();
    }

    /// The frame's head, which both saved formats share (this module's snapshot and the 1D
    /// meter's state): an 8-byte magic and a u32 format version.
    pub(crate) fn begin(&mut self, magic: &[u8; 8], version: u32) {
        self.put(magic);
        self.put(&version.to_le_bytes());
    }

    /// The frame's tail: the FNV-1a checksum of everything written before it.
    pub(crate) fn seal(&mut self) {
        let mut h = Fnv1a::new();
        h.bytes(&self.buf[..self.at]);
        self.put(&h.finish().to_le_bytes());
    }
}

/// Open `buf` as a frame (see [`Writer::begin`]) of `magic` and `version` with at least
/// `header` bytes before its checksum: a reader just past the version. Refuses short
/// input, another magic and another version, in that order.
pub(crate) fn open_frame<'a>(
    buf: &'a [u8],
    magic: &[u8; 8],
    version: u32,
    header: usize,
) -> Result<Reader<'a>, SnapshotError> {
    if buf.len() < 8 {
        return Err(SnapshotError::Truncated);
    }
    if &buf[..8] != magic {
        return Err(SnapshotError::BadMagic);
    }
    if buf.len() < header + 8 {
        return Err(SnapshotError::Truncated);
    }
    let mut r = Reader { buf, at: 8 };
    let found = r.u32();
    if found != version {
        return Err(SnapshotError::Version {
            found,
            expected: version,
        });
    }
    Ok(r)
}

/// Check that a frame is exactly `size` bytes (the size its header implies) and that its
/// last 8 are the checksum of the rest (see [`Writer::seal`]).
pub(crate) fn check_seal(buf: &[u8], size: usize) -> Result<(), SnapshotError> {
    if buf.len() < size {
        return Err(SnapshotError::Truncated);
    }
    if buf.len() > size {
        return Err(SnapshotError::Invalid);
    }
    let mut h = Fnv1a::new();
    h.bytes(&buf[..size - 8]);
    if h.finish() != (Reader { buf, at: size - 8 }).u64() {
        return Err(SnapshotError::Checksum);
    }
    Ok(())
}

/// Reads little-endian fields one after another (also used for the 1D meter's state).
pub(crate) struct Reader<'a> {
    pub(crate) buf: &'a [u8],
    pub(crate) at: usize,
}

impl Reader<'_> {
    pub(crate) fn take<const K: usize>(&mut self) -> [u8; K] {
        let mut out = [0; K];
        out.copy_from_slice(&self.buf[self.at..self.at + K]);
        self.at += K;
        out
    }
    pub(crate) fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    pub(crate) fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }
    pub(crate) fn f64(&mut self) -> f64 {
        f64::from_bits(self.u64())
    }
}

impl<const D: usize, const N: usize, const G: usize, const P: usize> System<D, N, G, P> {
    /// Bytes needed for a snapshot of the current state.
    pub fn snapshot_size(&self) -> usize {
        snapshot_size(D, self.len)
    }

    /// Write the state into `buf`; returns the bytes written.
    pub fn write_snapshot(&self, buf: &mut [u8]) -> Result<usize, Error> {
        if !self.ready {
            return Err(Error::NotReady);
        }
        let size = self.snapshot_size();
        if buf.len() < size {
            return Err(Error::BufferTooSmall {
                needed: size,
                have: buf.len(),
            });
        }
        let n = self.len;
        let mut w = Writer {
            buf: &mut buf[..size],
            at: 0,
        };
        w.begin(MAGIC, FORMAT_VERSION);
        w.put(&(D as u32).to_le_bytes());
        w.put(&(N as u64).to_le_bytes());
        w.put(&(n as u64).to_le_bytes());
        w.put(&self.step.to_le_bytes());
        for v in params_words(&self.params) {
            w.put(&v.to_bits().to_le_bytes());
        }
        w.put(&self.skin.to_bits().to_le_bytes());
        w.put(&self.overlap_limit.to_bits().to_le_bytes());
        w.put(&self.species[..n]);
        for q in &self.pos[..n] {
            for c in q {
                w.put(&c.to_le_bytes());
            }
        }
        for block in [&self.vel[..n], &self.force[..n]] {
            for v in block {
                for c in v {
                    w.put(&c.to_bits().to_le_bytes());
                }
            }
        }
        w.seal();
        Ok(size)
    }

    /// Restore a state written by [`write_snapshot`](Self::write_snapshot). Stepping on
    /// is bit-identical to never having stopped. On any [`Error::Snapshot`] nothing is
    /// changed; on [`Error::Crowded`] (the contacts overflow the pair capacity P, seen only
    /// once loaded) the system is left empty and not ready.
    pub fn restore_snapshot(&mut self, buf: &[u8]) -> Result<(), Error> {
        let header = decode_header::<D, N>(buf)?;
        let n = header.len;
        let mut r = Reader { buf, at: HEADER };
        let codes = &buf[HEADER..HEADER + n];
        if codes.iter().any(|&c| c > 1) {
            return Err(SnapshotError::Invalid.into());
        }
        // Velocities and carried forces must be finite, as in every state a system steps.
        let mut state = Reader {
            buf,
            at: HEADER + n + 8 * D * n,
        };
        if (0..2 * D * n).any(|_| !state.f64().is_finite()) {
            return Err(SnapshotError::Invalid.into());
        }
        r.at += n;
        // Everything is checked (the header admitted the parameters and the count): from
        // here on the system is overwritten.
        self.configure(&header.params, n);
        self.skin = header.skin;
        self.overlap_limit = header.overlap_limit;
        self.apply_overlap_limit();
        self.species[..n].copy_from_slice(codes);
        for q in self.pos[..n].iter_mut() {
            for c in q.iter_mut() {
                *c = r.u64();
            }
        }
        // The velocity floor of the step (a no-op on any snapshot a system wrote, whose
        // velocities already keep it, and whose carried forces are never subnormal).
        for v in self.vel[..n].iter_mut() {
            for c in v.iter_mut() {
                *c = flush_tiny(r.f64());
            }
        }
        for f in self.force[..n].iter_mut() {
            for c in f.iter_mut() {
                let value = r.f64();
                *c = if value.is_subnormal() { 0.0 } else { value };
            }
        }
        self.step = header.step;
        if let Err(e) = self.rebuild() {
            self.len = 0;
            return Err(e);
        }
        self.ready = true;
        Ok(())
    }

    /// The coordinates at which the neighbour list was last built, one per particle (fixed
    /// point, like [`coordinates`](Self::coordinates)).
    ///
    /// A snapshot does not hold them, since no result depends on the list: a restored
    /// system builds its list where it stands, so it rebuilds at other steps than the
    /// system that wrote the snapshot, and its work counters differ. A caller that wants
    /// those to be the same too saves these coordinates beside the snapshot and hands them
    /// to [`rebuild_neighbours_at`](Self::rebuild_neighbours_at) after the restore.
    pub fn neighbour_reference(&self) -> &[[u64; D]] {
        &self.nbr.reference[..self.len]
    }

    /// Build the neighbour list at `reference`, the [`neighbour_reference`] of the system
    /// whose snapshot this one restored, instead of where the particles stand: the same
    /// list as that system held, so that stepping on rebuilds it at the same steps as that
    /// system would have. The neighbour-list counters start again from 0 (that system
    /// counted this build), so a caller that adds them to the counts before the snapshot
    /// gets the counts of a run never stopped.
    ///
    /// The state, and so every result, is untouched: whatever `reference` holds, the next
    /// step rebuilds the list if it does not cover the particles where they stand.
    /// `reference` serves as scratch and is handed back as it came. Refused with
    /// [`Error::NotReady`] on a system that is not ready, and [`Error::LengthMismatch`]
    /// when `reference` does not hold one coordinate per particle; [`Error::Crowded`] when
    /// the touching pairs at `reference` overflow the pair capacity (the list is then
    /// dropped, and the next step builds one where the particles stand).
    ///
    /// [`neighbour_reference`]: Self::neighbour_reference
    pub fn rebuild_neighbours_at(&mut self, reference: &mut [[u64; D]]) -> Result<(), Error> {
        if !self.ready {
            return Err(Error::NotReady);
        }
        let n = self.len;
        if reference.len() != n {
            return Err(Error::LengthMismatch {
                species: n,
                positions: reference.len(),
                velocities: n,
            });
        }
        self.pos[..n].swap_with_slice(reference);
        let built = self.rebuild();
        self.pos[..n].swap_with_slice(reference);
        self.nbr.builds = 0;
        self.nbr.fallbacks = 0;
        self.counters.neighbour_builds = 0;
        self.counters.neighbour_fallbacks = 0;
        if built.is_err() {
            self.nbr.invalidate();
        }
        built
    }
}

struct Header {
    len: usize,
    step: u64,
    params: Params,
    skin: f64,
    overlap_limit: f64,
}

/// Check a snapshot's framing, checksum and parameters without touching any system.
fn decode_header<const D: usize, const N: usize>(buf: &[u8]) -> Result<Header, SnapshotError> {
    let mut r = open_frame(buf, MAGIC, FORMAT_VERSION, HEADER)?;
    let dim = r.u32();
    if dim != D as u32 {
        return Err(SnapshotError::Dimension {
            found: dim,
            expected: D as u32,
        });
    }
    let _writer_capacity = r.u64();
    let len = r.u64();
    if len > N as u64 {
        return Err(SnapshotError::Capacity {
            found: len,
            capacity: N as u64,
        });
    }
    let len = len as usize;
    check_seal(buf, snapshot_size(D, len))?;
    let step = r.u64();
    let mut w = [0.0; 14];
    for v in w.iter_mut() {
        *v = r.f64();
    }
    let skin = r.f64();
    let overlap_limit = r.f64();
    let params = Params {
        box_size: w[0],
        dt: w[1],
        stiffness: w[2],
        amplitude: w[3],
        frequency: w[4],
        species: [
            SpeciesParams {
                mass: w[5],
                diameter: w[6],
                tray_friction: w[7],
            },
            SpeciesParams {
                mass: w[8],
                diameter: w[9],
                tray_friction: w[10],
            },
        ],
        restitution: [[w[11], w[12]], [w[12], w[13]]],
    };
    params.validate().map_err(|_| SnapshotError::Invalid)?;
    // The checks of `set_neighbour_skin` and `set_overlap_limit`: a snapshot brings
    // nothing a setter would refuse.
    let skin_fits = skin > 0.0 && skin <= params.max_neighbour_skin();
    if !(skin_fits && overlap_limit > 0.0 && overlap_limit < 1.0) {
        return Err(SnapshotError::Invalid);
    }
    Ok(Header {
        len,
        step,
        params,
        skin,
        overlap_limit,
    })
}
