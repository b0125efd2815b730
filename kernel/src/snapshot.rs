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
//!
//! ## Frames
//!
//! The snapshot, the 1D meter's state ([`crate::meter`]) and the CLI's checkpoint file
//! (`cli/src/checkpoint.rs`) are all *frames*: an 8-byte magic, a u32 format version, a
//! body of the format's own, and the FNV-1a 64 ([`crate::hash`]) of every byte before it.
//! [`Writer`] writes one into a buffer the caller has sized; [`open_frame`] checks the
//! head, [`check_seal`] the length and checksum, and [`Reader`] reads the fields, every
//! read checked against the end of the buffer. They are public so that a format built
//! around the kernel's (the checkpoint, which holds a snapshot and a meter state) frames
//! its bytes the same way, with one implementation of the checks.

use crate::error::{Error, SnapshotError};
use crate::hash::Fnv1a;
use crate::params::params_words;
use crate::params::{Params, SpeciesParams};
use crate::settings::Settings;
use crate::system::{flush_tiny, System};

pub const MAGIC: &[u8; 8] = b"SHAKETRY";
pub const FORMAT_VERSION: u32 = 1;
const HEADER: usize = 168;

/// Bytes of a snapshot of `n` particles in `d` dimensions.
pub const fn snapshot_size(d: usize, n: usize) -> usize {
    HEADER + n * (1 + 24 * d) + 8
}

/// Writes a frame (see the module docs) field by field, little-endian, into a buffer the
/// caller sizes for all of it: [`begin`](Self::begin), the body's [`put`](Self::put)s,
/// then [`seal`](Self::seal), which says whether it all fitted. A put that does not fit
/// writes nothing, and nothing after it is written either.
#[derive(Debug)]
pub struct Writer<'a> {
    buf: &'a mut [u8],
    /// Bytes asked for so far (written, unless past the buffer's end).
    at: usize,
    /// A put did not fit; `at` keeps counting what was asked for.
    overflowed: bool,
}

impl<'a> Writer<'a> {
    /// A writer at the start of `buf`.
    pub fn new(buf: &'a mut [u8]) -> Self {
        Writer {
            buf,
            at: 0,
            overflowed: false,
        }
    }

    /// Bytes asked for so far: those written, while everything has fitted.
    pub fn position(&self) -> usize {
        self.at
    }

    /// Append `bytes`, if they fit in what is left of the buffer (else see
    /// [`seal`](Self::seal)).
    pub fn put(&mut self, bytes: &[u8]) {
        let end = self.at.saturating_add(bytes.len());
        match self.buf.get_mut(self.at..end) {
            Some(room) if !self.overflowed => room.copy_from_slice(bytes),
            _ => self.overflowed = true,
        }
        self.at = end;
    }

    /// Append a u64, little-endian.
    pub fn put_u64(&mut self, value: u64) {
        self.put(&value.to_le_bytes());
    }

    /// The frame's head: an 8-byte magic and a u32 format version.
    pub fn begin(&mut self, magic: &[u8; 8], version: u32) {
        self.put(magic);
        self.put(&version.to_le_bytes());
    }

    /// The frame's tail: the FNV-1a 64 checksum of everything written before it. Returns
    /// the frame's length, or [`Error::BufferTooSmall`] with the length it needed if any
    /// put (this one included) did not fit; the buffer's contents are then unspecified.
    pub fn seal(&mut self) -> Result<usize, Error> {
        if !self.overflowed {
            let mut h = Fnv1a::new();
            h.bytes(&self.buf[..self.at]);
            self.put(&h.finish().to_le_bytes());
        } else {
            self.at = self.at.saturating_add(8);
        }
        if self.overflowed {
            return Err(Error::BufferTooSmall {
                needed: self.at,
                have: self.buf.len(),
            });
        }
        Ok(self.at)
    }
}

/// Open `buf` as a frame of `magic` and `version` with at least `header` bytes before its
/// checksum: a reader just past the version (offset 12). Refuses short input
/// ([`SnapshotError::Truncated`]), another magic ([`SnapshotError::BadMagic`]) and another
/// version ([`SnapshotError::Version`]), in that order, so a format that reads several
/// versions opens again with the version found. The checksum is [`check_seal`]'s, once the
/// header has said how long the frame is.
pub fn open_frame<'a>(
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
    let found = r.u32()?;
    if found != version {
        return Err(SnapshotError::Version {
            found,
            expected: version,
        });
    }
    Ok(r)
}

/// Check that a frame is exactly `size` bytes (the size its header implies; shorter is
/// [`SnapshotError::Truncated`], longer [`SnapshotError::Invalid`]) and that its last 8 are
/// the checksum of the rest (see [`Writer::seal`]; else [`SnapshotError::Checksum`]).
pub fn check_seal(buf: &[u8], size: usize) -> Result<(), SnapshotError> {
    if buf.len() < size || size < 8 {
        return Err(SnapshotError::Truncated);
    }
    if buf.len() > size {
        return Err(SnapshotError::Invalid);
    }
    let mut h = Fnv1a::new();
    h.bytes(&buf[..size - 8]);
    if h.finish() != (Reader { buf, at: size - 8 }).u64()? {
        return Err(SnapshotError::Checksum);
    }
    Ok(())
}

/// Reads a frame's fields one after another, little-endian (from [`open_frame`]). A read
/// past the end of the buffer is [`SnapshotError::Truncated`] and reads nothing.
#[derive(Debug)]
pub struct Reader<'a> {
    buf: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    /// The offset of the next read.
    pub fn position(&self) -> usize {
        self.at
    }

    /// The next `len` bytes.
    pub fn bytes(&mut self, len: usize) -> Result<&'a [u8], SnapshotError> {
        let end = self
            .at
            .checked_add(len)
            .filter(|&e| e <= self.buf.len())
            .ok_or(SnapshotError::Truncated)?;
        let out = &self.buf[self.at..end];
        self.at = end;
        Ok(out)
    }

    fn array<const K: usize>(&mut self) -> Result<[u8; K], SnapshotError> {
        let mut out = [0; K];
        out.copy_from_slice(self.bytes(K)?);
        Ok(out)
    }

    pub fn u32(&mut self) -> Result<u32, SnapshotError> {
        self.array().map(u32::from_le_bytes)
    }

    pub fn u64(&mut self) -> Result<u64, SnapshotError> {
        self.array().map(u64::from_le_bytes)
    }

    /// An f64 from its bit pattern.
    pub fn f64(&mut self) -> Result<f64, SnapshotError> {
        self.u64().map(f64::from_bits)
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
        let mut w = Writer::new(&mut buf[..size]);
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
        w.seal()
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
        for _ in 0..2 * D * n {
            if !state.f64()?.is_finite() {
                return Err(SnapshotError::Invalid.into());
            }
        }
        r.bytes(n)?;
        // Everything is checked (the header admitted the parameters and the count, and the
        // frame's size, so no read below can fail): from here on the system is overwritten.
        self.configure(&header.params, n);
        self.skin = header.skin;
        self.overlap_limit = header.overlap_limit;
        self.apply_overlap_limit();
        self.species[..n].copy_from_slice(codes);
        for q in self.pos[..n].iter_mut() {
            for c in q.iter_mut() {
                *c = r.u64()?;
            }
        }
        // The velocity floor of the step (a no-op on any snapshot a system wrote, whose
        // velocities already keep it, and whose carried forces are never subnormal).
        for v in self.vel[..n].iter_mut() {
            for c in v.iter_mut() {
                *c = flush_tiny(r.f64()?);
            }
        }
        for f in self.force[..n].iter_mut() {
            for c in f.iter_mut() {
                let value = r.f64()?;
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
        &self.nbr.references()[..self.len]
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
        self.nbr.reset_counts();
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
    let dim = r.u32()?;
    if dim != D as u32 {
        return Err(SnapshotError::Dimension {
            found: dim,
            expected: D as u32,
        });
    }
    let _writer_capacity = r.u64()?;
    let len = r.u64()?;
    if len > N as u64 {
        return Err(SnapshotError::Capacity {
            found: len,
            capacity: N as u64,
        });
    }
    let len = len as usize;
    check_seal(buf, snapshot_size(D, len))?;
    let step = r.u64()?;
    let mut w = [0.0; 14];
    for v in w.iter_mut() {
        *v = r.f64()?;
    }
    let skin = r.f64()?;
    let overlap_limit = r.f64()?;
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
    // The settings' own checks (those of `set_neighbour_skin` and `set_overlap_limit`):
    // a snapshot brings nothing a setter would refuse. The skin is the one in use, never
    // 0 (automatic).
    let settings = Settings {
        neighbour_skin: skin,
        overlap_limit,
        ..Settings::default()
    };
    if !(skin > 0.0 && settings.validate(&params).is_ok()) {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A buffer too short for the frame is reported by `seal` with the length needed, at
    /// every length short of it, and never panics; nothing is written past the end.
    #[test]
    fn a_short_buffer_is_an_error_not_a_panic() {
        for len in 0..31 {
            let mut buf = [0u8; 40];
            let (room, rest) = buf.split_at_mut(len);
            let mut w = Writer::new(room);
            w.begin(b"TESTTEST", 7);
            w.put_u64(0x0102_0304_0506_0708);
            w.put(b"abc");
            assert_eq!(
                w.seal(),
                Err(Error::BufferTooSmall {
                    needed: 31,
                    have: len
                }),
                "{len} bytes"
            );
            assert!(rest.iter().all(|&b| b == 0), "wrote past {len} bytes");
        }
    }

    /// A frame written with `Writer` opens, checks and reads back; every damage is refused
    /// with its own error, and no read runs past the end.
    #[test]
    fn a_frame_reads_back_and_refuses_damage() {
        let mut buf = [0u8; 12 + 8 + 3 + 8];
        let mut w = Writer::new(&mut buf);
        w.begin(b"TESTTEST", 7);
        w.put_u64(0x0102_0304_0506_0708);
        w.put(b"abc");
        assert_eq!(w.seal(), Ok(31));
        assert_eq!(w.position(), 31);
        assert_eq!(buf.len(), 31);

        let mut r = open_frame(&buf, b"TESTTEST", 7, 11).unwrap();
        check_seal(&buf, buf.len()).unwrap();
        assert_eq!(r.position(), 12);
        assert_eq!(r.u64(), Ok(0x0102_0304_0506_0708));
        assert_eq!(r.bytes(3), Ok(&b"abc"[..]));
        let mut h = Fnv1a::new();
        h.bytes(&buf[..buf.len() - 8]);
        assert_eq!(r.u64(), Ok(h.finish()));
        // Past the end: refused, and nothing is consumed.
        assert_eq!(r.u32(), Err(SnapshotError::Truncated));
        assert_eq!(r.bytes(usize::MAX), Err(SnapshotError::Truncated));
        assert_eq!(r.position(), buf.len());

        let open = |b: &[u8]| open_frame(b, b"TESTTEST", 7, 11).map(|_| ());
        assert_eq!(open(&buf[..7]), Err(SnapshotError::Truncated));
        assert_eq!(
            open_frame(&buf, b"OTHERMAG", 7, 11).map(|_| ()),
            Err(SnapshotError::BadMagic)
        );
        assert_eq!(open(&buf[..18]), Err(SnapshotError::Truncated));
        assert_eq!(
            open_frame(&buf, b"TESTTEST", 8, 11).map(|_| ()),
            Err(SnapshotError::Version {
                found: 7,
                expected: 8
            })
        );
        assert_eq!(
            check_seal(&buf[..buf.len() - 1], buf.len()),
            Err(SnapshotError::Truncated)
        );
        assert_eq!(check_seal(&buf, buf.len() - 1), Err(SnapshotError::Invalid));
        let mut flipped = buf;
        flipped[20] ^= 1;
        assert_eq!(
            check_seal(&flipped, flipped.len()),
            Err(SnapshotError::Checksum)
        );
    }
}
