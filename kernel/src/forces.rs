//! The contact forces of Eq. 2 (each pair's f_ij by Eq. 3, `contact.rs`), over the near
//! list in its fixed order, so each particle sums its partners in ascending index.

use crate::contact::{contact_force_at, squared_length, Contact};
use crate::error::Error;
use crate::neighbours::{OWNER_BITS, OWNER_MASK};
use crate::slot::{slot, slot_mut};
use crate::system::System;
use crate::torus::{Spread, Torus};

/// Pairs handled per batch in the force loop.
const CHUNK: usize = 64;

impl<const D: usize, const N: usize, const G: usize, const P: usize> System<D, N, G, P> {
    /// The contact forces of Eq. 2 at the current coordinates and velocities, accumulated
    /// into the force array, which the pass before (`kick_drift`, or `start`) cleared. The
    /// tray friction, which Eq. 2 adds after all contacts, is added by the pass that follows
    /// (`kick_drift`, `close_kick` or `add_friction`), which reads the same velocities.
    pub(crate) fn compute_forces(&mut self) -> Result<(), Error> {
        let p = &self.params;
        let stiffness = p.stiffness;
        let unit = self.torus.unit;
        // Whole arrays, read through `slot`: the listed indices are below n <= N.
        let (pos, vel) = (&self.pos, &self.vel);
        let force = &mut self.force;
        let [[ll, ls], [sl, ss]] = self.laws;
        let laws_flat = [ll, ls, sl, ss];
        let (owners, partners) = self.nbr.near_pairs();
        let mut contacts = 0u64;
        let mut deepest = 0.0f64;
        // The listed pairs in order (rows ascending, partners ascending), in chunks: first
        // the touching pairs of a chunk are picked without branching on the (random) contact
        // test, then their forces are added to i and subtracted from j. So particle i sums
        // its partners in ascending index, the order the whole kernel is defined by.
        // The first pass tests each listed pair on its offset in blocks of 2^32 units (the
        // offsets' high halves, exact in f64; see `Spread`) against the reach widened by two
        // blocks, which keeps every touching pair and now and then one a few 1e-8 cm apart;
        // the exact test in cm follows in `contact_force_at`, so the result bits are those
        // of testing in cm alone.
        let mut near_sq = [0.0; 4];
        for (t, law) in laws_flat.iter().enumerate() {
            near_sq[t] = Spread::<D>::within_sq(law.reach, self.torus.per_cm);
        }
        // Per picked pair of a chunk: the pair (its owner and partner entries) and its
        // fixed-point offset.
        let mut touching = [[0u32; 2]; CHUNK];
        let mut offsets = [[0i64; D]; CHUNK];
        for (owner_chunk, partner_chunk) in owners.chunks(CHUNK).zip(partners.chunks(CHUNK)) {
            let mut m = 0;
            let near = |owner: u32, partner: u32| {
                let (i, j) = ((owner & OWNER_MASK) as usize, partner as usize);
                let off = Torus::offsets(slot(pos, i), slot(pos, j));
                let d_sq = Spread::block_length_sq(&off);
                (d_sq <= near_sq[(owner >> OWNER_BITS) as usize], off)
            };
            // Two pairs a turn, walked by slices (no index to check against the chunk).
            let pairs = owner_chunk
                .chunks_exact(2)
                .zip(partner_chunk.chunks_exact(2));
            for (o, p) in pairs {
                let ((n0, o0), (n1, o1)) = (near(o[0], p[0]), near(o[1], p[1]));
                // m is at most the number of pairs before this one, below CHUNK.
                touching[m % CHUNK] = [o[0], p[0]];
                offsets[m % CHUNK] = o0;
                m += n0 as usize;
                touching[m % CHUNK] = [o[1], p[1]];
                offsets[m % CHUNK] = o1;
                m += n1 as usize;
            }
            if let (&[owner], &[partner]) = (
                owner_chunk.chunks_exact(2).remainder(),
                partner_chunk.chunks_exact(2).remainder(),
            ) {
                let (n0, o0) = near(owner, partner);
                touching[m % CHUNK] = [owner, partner];
                offsets[m % CHUNK] = o0;
                m += n0 as usize;
            }
            for (&[owner, partner], off) in touching[..m].iter().zip(&offsets[..m]) {
                let (i, j) = ((owner & OWNER_MASK) as usize, partner as usize);
                let mut dr = [0.0; D];
                for a in 0..D {
                    dr[a] = off[a] as f64 * unit;
                }
                let d_sq = squared_length(dr);
                let law = &laws_flat[(owner >> OWNER_BITS) as usize];
                let relative_velocity = || {
                    let mut dv = [0.0; D];
                    for a in 0..D {
                        dv[a] = slot(vel, i)[a] - slot(vel, j)[a];
                    }
                    dv
                };
                match contact_force_at(dr, d_sq, relative_velocity, law, stiffness) {
                    Contact::Apart => {}
                    Contact::Force(f, overlap) => {
                        contacts += 1;
                        deepest = if overlap > deepest { overlap } else { deepest };
                        for a in 0..D {
                            slot_mut(force, i)[a] += f[a];
                            slot_mut(force, j)[a] -= f[a];
                        }
                    }
                    Contact::TooDeep(overlap) => {
                        return Err(Error::DeepOverlap {
                            step: self.step,
                            i,
                            j,
                            overlap,
                            limit: law.max_overlap,
                        })
                    }
                }
            }
        }
        self.counters.contacts = contacts;
        self.counters.deepest_overlap = deepest;
        if deepest > self.counters.deepest_overlap_seen {
            self.counters.deepest_overlap_seen = deepest;
        }
        Ok(())
    }
}
