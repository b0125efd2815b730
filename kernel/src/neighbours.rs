//! Neighbour search: a cell list that builds a Verlet list, all in fixed storage.
//!
//! The list holds, for each particle i, the partners j > i whose distance was below
//! `reach_ij + skin` when the list was built (tested on the offsets' high halves, so now and
//! then a pair a few 1e-8 cm further is listed too), sorted by j. It stays valid while no pair
//! distance can have shrunk by more than the skin; [`Neighbours::covers`] checks that with
//! a bound that ignores any motion common to all particles (the tray drives everyone
//! along x), so co-moving particles do not force rebuilds.
//!
//! Which pairs are *in contact* — and therefore every force and every bit of the result —
//! does not depend on the skin, the cell size or when the list was rebuilt: the list is
//! only a superset of the contacts, traversed in a fixed order.

use crate::contact::PairLaw;
use crate::slot::slot;
use crate::torus::{Spread, Torus};

/// Fixed-capacity cell list and Verlet list for up to `N` particles in up to `G` cells,
/// holding up to `P` pairs.
pub(crate) struct Neighbours<const D: usize, const N: usize, const G: usize, const P: usize> {
    /// All rows, back to back: row i is `partners[row_end[i-1]..row_end[i]]`.
    partners: [u32; P],
    /// The row (first particle i) of each listed pair, so the pairs can be walked flat,
    /// with the pair's species combination 2 s_i + s_j in the top two bits.
    owners: [u32; P],
    row_end: [u32; N],
    /// Coordinates when the list was built.
    reference: [[u64; D]; N],
    /// Scratch: end of each cell's run in `cell_next` (also lent to the order parameter).
    cell_head: [u32; G],
    /// Scratch: the particles, sorted by cell.
    cell_next: [u32; N],
    /// Skin of the list now held (0 after an overflow fallback), cm.
    held_skin: f64,
    /// Number of list builds, and of builds that overflowed a row and fell back to skin 0.
    builds: u64,
    fallbacks: u64,
    /// Cells per side of the last build.
    cells_per_side: usize,
    /// The near list: the listed pairs that were within reach + margin when it was last
    /// filtered, in list order, as the range `near_from..near_to` of the pair storage
    /// (after the list itself, or the whole list when there is no room).
    near_from: usize,
    near_to: usize,
    /// How much pair distances may still shrink (cm) before the near list must be
    /// filtered again; not positive: filter before the next use.
    near_slack: f64,
}

/// Bits of a particle index in [`Neighbours::owners`]; the two above hold the pair type.
pub(crate) const OWNER_BITS: u32 = 30;
/// Mask of the particle index in an `owners` entry.
pub(crate) const OWNER_MASK: u32 = (1 << OWNER_BITS) - 1;

impl<const D: usize, const N: usize, const G: usize, const P: usize> Neighbours<D, N, G, P> {
    const INDEX_FITS: () = assert!(
        N <= OWNER_MASK as usize,
        "particle capacity must stay below 2^30"
    );
    /// `row_end` holds pair indices up to P as u32.
    const PAIRS_FIT: () = assert!(
        P <= u32::MAX as usize,
        "pair capacity must fit a u32 (row ends are u32)"
    );

    pub const fn new() -> Self {
        #[allow(clippy::let_unit_value)]
        let () = Self::INDEX_FITS;
        #[allow(clippy::let_unit_value)]
        let () = Self::PAIRS_FIT;
        Neighbours {
            partners: [0; P],
            owners: [0; P],
            row_end: [0; N],
            reference: [[0; D]; N],
            cell_head: [0; G],
            cell_next: [0; N],
            held_skin: 0.0,
            builds: 0,
            fallbacks: 0,
            cells_per_side: 0,
            near_from: 0,
            near_to: 0,
            near_slack: 0.0,
        }
    }

    /// Forget the list, so the next [`covers`](Self::covers) asks for a rebuild.
    pub fn invalidate(&mut self) {
        self.held_skin = -1.0;
        self.near_slack = 0.0;
    }

    /// Filter the near list from the list: the pairs whose offset in blocks (see [`Spread`])
    /// is within `near_sq[type]` (squared, blocks, by pair type 2 s_i + s_j), which is
    /// reach + `margin` widened by two blocks. It then holds every pair that can touch until
    /// pair distances have shrunk by `margin` in all. Without room for it after the list
    /// the whole list serves.
    pub fn filter_near(
        &mut self,
        pos: &[[u64; D]; N],
        len: usize,
        near_sq: &[f64; 4],
        margin: f64,
    ) {
        let pairs = self.pair_count(len);
        self.near_slack = margin;
        // The last slot is scratch for the branch-free writes; it must lie past the list.
        if pairs + 1 >= P {
            (self.near_from, self.near_to) = (0, pairs);
            return;
        }
        let mut end = pairs;
        for k in 0..pairs {
            let (owner, j) = (self.owners[k], self.partners[k]);
            let i = (owner & OWNER_MASK) as usize;
            let d_sq =
                Spread::block_length_sq(&Torus::offsets(slot(pos, i), slot(pos, j as usize)));
            let slot = end.min(P - 1);
            self.owners[slot] = owner;
            self.partners[slot] = j;
            end += (d_sq <= near_sq[(owner >> OWNER_BITS) as usize]) as usize;
        }
        if end >= P - 1 {
            (self.near_from, self.near_to) = (0, pairs);
        } else {
            (self.near_from, self.near_to) = (pairs, end);
        }
    }

    /// Whether the list still holds every pair that can be in contact, given the per-axis
    /// range `spread` of the particles' fixed-point displacements since the build and the
    /// coordinates `pos` now.
    ///
    /// For any common shift u, |d_ij(now) - d_ij(build)| <= |dr_i - u| + |dr_j - u|, so the
    /// list holds while 2 max_i |dr_i - u| < skin. With u the centre of the displacement
    /// box, the box's half-diagonal bounds every |dr_i - u| at no cost; only when that
    /// bound fails is the exact maximum computed (one more pass), which keeps a list
    /// about a third longer.
    pub fn covers(&self, spread: &Spread<D>, unit: f64, pos: &[[u64; D]]) -> bool {
        if self.held_skin < 0.0 {
            return false;
        }
        if self.covers_by_box(spread, unit) {
            return true;
        }
        // Any common shift gives a valid bound; the box centre is a good one.
        let mut centre = [0i64; D];
        for a in 0..D {
            centre[a] = ((spread.lo[a] + spread.hi[a] + 1.0) * Spread::<D>::HALF_BLOCK) as i64;
        }
        let mut widest_sq = 0.0f64;
        for (q, r) in pos.iter().zip(&self.reference[..pos.len()]) {
            let mut d_sq = 0.0;
            for a in 0..D {
                let d = Torus::offset(q[a], r[a]).wrapping_sub(centre[a]) as f64 * unit;
                d_sq += d * d;
            }
            widest_sq = if d_sq > widest_sq { d_sq } else { widest_sq };
        }
        4.0 * widest_sq < self.held_skin * self.held_skin * 0.999
    }

    /// The half-diagonal bound of [`covers`](Self::covers).
    fn covers_by_box(&self, spread: &Spread<D>, unit: f64) -> bool {
        let mut half_diag_sq = 0.0;
        for a in 0..D {
            // The offsets lie in [lo, hi + 1) blocks.
            let half = (spread.hi[a] - spread.lo[a] + 1.0) * Spread::<D>::HALF_BLOCK * unit;
            half_diag_sq += half * half;
        }
        // 2 |dr - u| <= skin, with a margin far above round-off (NaN for an empty spread:
        // false, so the exact pass decides).
        4.0 * half_diag_sq < self.held_skin * self.held_skin * 0.999
    }

    /// The near list, as its pairs' rows (with the pair type in the top bits, see
    /// [`OWNER_BITS`]) and partners, in list order.
    #[inline(always)]
    pub(crate) fn near_pairs(&self) -> (&[u32], &[u32]) {
        let near = self.near_from..self.near_to;
        (&self.owners[near.clone()], &self.partners[near])
    }

    /// Pair distances may have shrunk by `by` cm more since the near list was filtered.
    #[inline(always)]
    pub(crate) fn near_shrunk(&mut self, by: f64) {
        self.near_slack -= by;
    }

    /// Whether the near list must be filtered again before its next use (NaN included).
    #[inline(always)]
    pub(crate) fn near_is_stale(&self) -> bool {
        !(self.near_slack > 0.0)
    }

    /// The coordinates the list was built at, for all `N` slots.
    #[inline(always)]
    pub(crate) fn references(&self) -> &[[u64; D]; N] {
        &self.reference
    }

    /// List builds so far, and of those the ones that fell back to skin 0.
    pub(crate) fn builds(&self) -> u64 {
        self.builds
    }
    pub(crate) fn fallbacks(&self) -> u64 {
        self.fallbacks
    }
    /// Start the build counts again (a new or restored state).
    pub(crate) fn reset_counts(&mut self) {
        (self.builds, self.fallbacks) = (0, 0);
    }

    /// Skin of the list now held, cm (0 after an overflow fallback, negative if none).
    pub fn held_skin(&self) -> f64 {
        self.held_skin
    }

    /// Number of listed pairs.
    #[inline(always)]
    pub fn pair_count(&self, len: usize) -> usize {
        if len == 0 {
            0
        } else {
            self.row_end[len - 1] as usize
        }
    }

    /// Partners j > i of particle i, ascending.
    #[inline(always)]
    pub fn row(&self, i: usize) -> &[u32] {
        let start = if i == 0 {
            0
        } else {
            self.row_end[i - 1] as usize
        };
        &self.partners[start..self.row_end[i] as usize]
    }

    /// Offsets of coordinate `q` from its reference along each axis (fixed point).
    #[inline(always)]
    pub fn moved(&self, i: usize, q: &[u64; D]) -> [i64; D] {
        Torus::offsets(q, &self.reference[i])
    }

    /// Rebuild the list for the first `species.len()` particles of `pos` with the given
    /// skin. If the pair storage would
    /// overflow, the list is rebuilt with skin 0 (exact for these positions, so the next
    /// step rebuilds again) and `fallbacks` counts it. Returns the number of pairs listed,
    /// or the index of the particle at which even the touching pairs overflowed `P`.
    pub(crate) fn build(
        &mut self,
        pos: &[[u64; D]; N],
        species: &[u8],
        torus: &Torus,
        laws: &[[PairLaw; 2]; 2],
        max_reach: f64,
        skin: f64,
    ) -> Result<usize, usize> {
        self.builds += 1;
        // The near list is filtered from this list, so it goes with it.
        self.near_slack = 0.0;
        match self.try_build(pos, species, torus, laws, max_reach, skin) {
            Ok(pairs) => Ok(pairs),
            Err(_) => {
                self.fallbacks += 1;
                let result = self.try_build(pos, species, torus, laws, max_reach, 0.0);
                if result.is_err() {
                    // The failed build left rows half written (and the rest holding the cell
                    // sort's slots): leave an empty list instead, so that every reader of the
                    // rows (`row`, `pair_count`) stays in bounds.
                    let n = species.len().min(N);
                    self.row_end[..n].fill(0);
                    self.invalidate();
                }
                result
            }
        }
    }

    fn try_build(
        &mut self,
        pos: &[[u64; D]; N],
        species: &[u8],
        torus: &Torus,
        laws: &[[PairLaw; 2]; 2],
        max_reach: f64,
        skin: f64,
    ) -> Result<usize, usize> {
        let n = species.len().min(N);
        // Cells half a cutoff wide, searched two cells out, cover the cutoff with less area
        // than cells a cutoff wide searched one out (a 2.5 x 2.5 instead of a 3 x 3 cutoff
        // square, about 30% fewer candidates), as long as the grid has five cells a side.
        let cutoff = max_reach + skin;
        let (side, reach) = match self.grid_side(torus.side, 0.5 * cutoff) {
            fine if fine >= 5 => (fine, 2),
            _ => (self.grid_side(torus.side, cutoff), 1),
        };
        self.cells_per_side = side;
        // Counting sort of the particles by cell: afterwards `order` lists them cell by
        // cell (ascending index within a cell) and `cell_head[c]` is the end of cell c in it.
        self.sort_by_cell(&pos[..n], side);
        for i in 0..n {
            // row_end: scratch until rebuilt. The entry carries the species in its top bit.
            self.cell_next[self.row_end[i] as usize] = i as u32 | ((species[i] as u32 & 1) << 31);
        }
        // Squared cutoffs in blocks of 2^32 units (see `Spread`): every pair within reach
        // + skin is kept.
        let mut cutoff_sq = [[0.0; 2]; 2];
        for a in 0..2 {
            for b in 0..2 {
                cutoff_sq[a][b] = Spread::<D>::within_sq(laws[a][b].reach + skin, torus.per_cm);
            }
        }
        // Distinct neighbouring-cell offsets along one axis, -reach..=reach (a small grid
        // must not visit the same cell twice).
        let offsets: &[usize] = match (side, reach) {
            (1, _) => &[0],
            (2, _) => &[0, 1],
            (_, 1) => &[side - 1, 0, 1],
            _ => &[side - 2, side - 1, 0, 1, 2],
        };
        let wrap = |c: usize| if c >= side { c - side } else { c };
        let order = &self.cell_next;
        let heads = &self.cell_head;
        // The run of sorted slots of cells first..=last (consecutive in the sorted order).
        let run_of = |first: usize, last: usize| {
            let from = if first == 0 {
                0
            } else {
                heads[first - 1] as usize
            };
            (from, heads[last] as usize)
        };
        // Candidates of one particle gathered from its stencil rows (see below).
        const GATHER: usize = 16;
        const ROWS: usize = 5;
        // Room for ROWS * GATHER candidates, a power of two so that indices can be masked.
        const GATHERED: usize = 128;
        const _: () = assert!(ROWS * GATHER <= GATHERED);
        let mut gathered = [0u32; GATHERED];
        let mut end = 0usize;
        for i in 0..n {
            let qi = pos[i];
            let si = (species[i] & 1) as usize;
            let start = end;
            // The stencil's cells, row by row; along x the cells of a stencil row are one
            // run of the sorted order unless the row wraps.
            let hx = Torus::bin(qi[0], side);
            let hy = Torus::bin(qi[D - 1], side);
            let rows = if D == 1 { 1 } else { offsets.len() };
            // First cell of stencil row r (the line itself in 1D).
            let row_start = |r: usize| {
                if D == 1 {
                    0
                } else {
                    side * wrap(hy + offsets[r])
                }
            };
            let whole_row = offsets.len() == 2 * reach + 1 && hx >= reach && hx + reach < side;
            let cut = &cutoff_sq[si];
            // The common case, five whole rows of at most GATHER candidates each: the rows are
            // copied in fixed-size pieces into one list and scanned in one loop, so that the
            // loop's end is mispredicted once per particle rather than once per row.
            let mut runs = [(0usize, 0usize); ROWS];
            let mut fits = D == 2 && whole_row && rows == ROWS;
            if fits {
                for (r, run) in runs.iter_mut().enumerate() {
                    let row = row_start(r);
                    *run = run_of(row + hx - reach, row + hx + reach);
                    fits &= run.1 - run.0 <= GATHER && run.0 + GATHER <= order.len();
                }
            }
            if fits {
                let mut len = 0;
                for &(from, to) in &runs {
                    gathered[len..len + GATHER].copy_from_slice(&order[from..from + GATHER]);
                    len += to - from;
                }
                // Only partners j > i are listed: keep those (in place, in order, without
                // branching), so that the distance test runs on about half the candidates.
                let mut kept = 0;
                for k in 0..len {
                    let entry = gathered[k % GATHERED];
                    gathered[kept % GATHERED] = entry;
                    kept += ((entry & !(1 << 31)) as usize > i) as usize;
                }
                end = scan_run::<false, D, N, P>(
                    &gathered[..kept],
                    i,
                    qi,
                    cut,
                    pos,
                    &mut self.partners,
                    end,
                );
            } else {
                let partners = &mut self.partners;
                let mut scan = |(from, to): (usize, usize), end| {
                    scan_run::<true, D, N, P>(&order[from..to], i, qi, cut, pos, partners, end)
                };
                for r in 0..rows {
                    let row = row_start(r);
                    if whole_row {
                        end = scan(run_of(row + hx - reach, row + hx + reach), end);
                    } else {
                        for &o in offsets {
                            let c = row + wrap(hx + o);
                            end = scan(run_of(c, c), end);
                        }
                    }
                }
            }
            // The last slot is scratch for the branch-free writes.
            if end >= P {
                return Err(i);
            }
            sort_ascending(&mut self.partners[start..end]);
            for (owner, &j) in self.owners[start..end]
                .iter_mut()
                .zip(&self.partners[start..end])
            {
                *owner = i as u32 | ((2 * si as u32 + species[j as usize] as u32) << OWNER_BITS);
            }
            self.row_end[i] = end as u32;
        }
        let pairs = end;
        self.reference[..n].copy_from_slice(&pos[..n]);
        self.held_skin = skin;
        Ok(pairs)
    }

    /// Renumber the particles in cell order (row-major on a grid of `side` cells per side,
    /// capped by G; ascending old index within a cell), permuting `pos` and `species` in
    /// place. Uses the cell scratch; invalidates the list.
    pub fn number_spatially(&mut self, pos: &mut [[u64; D]], species: &mut [u8], side: usize) {
        const DONE: u32 = 1 << 31;
        let n = pos.len();
        if n >= DONE as usize {
            return;
        }
        let cap = if D == 1 { G } else { isqrt(G) };
        let side = side.clamp(1, cap.max(1));
        self.sort_by_cell(pos, side);
        // dest[i]: the new index of particle i.
        let dest = &mut self.row_end;
        // Apply the permutation cycle by cycle, marking each visited slot.
        for start in 0..n {
            if dest[start] & DONE != 0 {
                continue;
            }
            let (mut q, mut s) = (pos[start], species[start]);
            let mut at = start;
            loop {
                let to = dest[at] as usize;
                dest[at] |= DONE;
                core::mem::swap(&mut q, &mut pos[to]);
                core::mem::swap(&mut s, &mut species[to]);
                if to == start {
                    break;
                }
                at = to;
            }
        }
        self.invalidate();
    }

    /// Counting sort by cell on a grid of `side`^D cells: afterwards `row_end[i]` is particle
    /// i's slot in cell order (cells ascending, indices ascending within a cell) and
    /// `cell_head[c]` is the end of cell c's run of slots.
    fn sort_by_cell(&mut self, pos: &[[u64; D]], side: usize) {
        let cells = side.pow(D as u32);
        for head in self.cell_head[..cells].iter_mut() {
            *head = 0;
        }
        for (i, q) in pos.iter().enumerate() {
            let c = cell_of(q, side);
            self.row_end[i] = c as u32;
            self.cell_head[c] += 1;
        }
        let mut sum = 0u32;
        for head in self.cell_head[..cells].iter_mut() {
            let count = *head;
            *head = sum;
            sum += count;
        }
        for slot in self.row_end[..pos.len()].iter_mut() {
            let c = *slot as usize;
            *slot = self.cell_head[c];
            self.cell_head[c] += 1;
        }
    }

    /// Cells per side: as many as fit with each cell at least `cutoff` wide, within the
    /// grid capacity G (fewer, larger cells are slower but still exact).
    fn grid_side(&self, box_side: f64, cutoff: f64) -> usize {
        let mut side = libm::floor(box_side / cutoff) as usize;
        let cap = if D == 1 { G } else { isqrt(G) };
        if side > cap {
            side = cap;
        }
        side.max(1)
    }
}

impl<const D: usize, const N: usize, const G: usize, const P: usize> Default
    for Neighbours<D, N, G, P>
{
    fn default() -> Self {
        Self::new()
    }
}

impl<const D: usize, const N: usize, const G: usize, const P: usize> core::fmt::Debug
    for Neighbours<D, N, G, P>
{
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Neighbours")
            .field("held_skin", &self.held_skin)
            .field("builds", &self.builds)
            .field("fallbacks", &self.fallbacks)
            .field("cells_per_side", &self.cells_per_side)
            .finish_non_exhaustive()
    }
}

/// Linear cell index of a coordinate on a grid of `side`^D cells.
#[inline(always)]
fn cell_of<const D: usize>(q: &[u64; D], side: usize) -> usize {
    let mut c = 0;
    for a in (0..D).rev() {
        c = c * side + Torus::bin(q[a], side);
    }
    c
}

/// Append to `partners` (from slot `end`) the candidates j of `run` (entries j | s_j << 31)
/// that are partners of particle i: j > i (tested if `ORDER`, else already true of every
/// candidate) and within the squared cutoff for j's species, in blocks. Branch-free: every
/// candidate is written and kept only if it qualifies (the tests are as good as random);
/// the last slot of `partners` is scratch. Returns the new end.
#[inline(always)]
fn scan_run<const ORDER: bool, const D: usize, const N: usize, const P: usize>(
    run: &[u32],
    i: usize,
    qi: [u64; D],
    cutoff_sq: &[f64; 2],
    pos: &[[u64; D]; N],
    partners: &mut [u32; P],
    mut end: usize,
) -> usize {
    for &entry in run {
        let j = entry & !(1 << 31);
        let ju = j as usize;
        let d_sq = Spread::block_length_sq(&Torus::offsets(&qi, slot(pos, ju)));
        let keep = (!ORDER || ju > i) & (d_sq <= cutoff_sq[(entry >> 31) as usize]);
        partners[end.min(P - 1)] = j;
        end += keep as usize;
    }
    end
}

fn isqrt(n: usize) -> usize {
    let mut r = libm::sqrt(n as f64) as usize;
    while r * r > n {
        r -= 1;
    }
    while (r + 1) * (r + 1) <= n {
        r += 1;
    }
    r
}

fn sort_ascending(row: &mut [u32]) {
    for k in 1..row.len() {
        let v = row[k];
        let mut m = k;
        while m > 0 && row[m - 1] > v {
            row[m] = row[m - 1];
            m -= 1;
        }
        row[m] = v;
    }
}

#[cfg(test)]
mod tests;
