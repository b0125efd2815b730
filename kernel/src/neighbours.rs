//! Neighbour search: a cell list that builds a Verlet list, all in fixed storage.
//!
//! The list holds, for each particle i, the partners j > i whose distance was below
//! `reach_ij + skin` when the list was built, sorted by j. It stays valid while no pair
//! distance can have shrunk by more than the skin; [`Neighbours::covers`] checks that with
//! a bound that ignores any motion common to all particles (the tray drives everyone
//! along x), so co-moving particles do not force rebuilds.
//!
//! Which pairs are *in contact* — and therefore every force and every bit of the result —
//! does not depend on the skin, the cell size or when the list was rebuilt: the list is
//! only a superset of the contacts, traversed in a fixed order.

use crate::contact::PairLaw;
use crate::torus::Torus;

/// Fixed-capacity cell list and Verlet list for up to `N` particles in up to `G` cells,
/// holding up to `P` pairs.
pub struct Neighbours<const D: usize, const N: usize, const G: usize, const P: usize> {
    /// All rows, back to back: row i is `partners[row_end[i-1]..row_end[i]]`.
    pub(crate) partners: [u32; P],
    /// The row (first particle i) of each listed pair, so the pairs can be walked flat,
    /// with the pair's species combination 2 s_i + s_j in the top two bits.
    pub(crate) owners: [u32; P],
    pub(crate) row_end: [u32; N],
    /// Coordinates when the list was built.
    pub(crate) reference: [[u64; D]; N],
    /// Scratch: end of each cell's run in `cell_next` (also lent to the order parameter).
    pub(crate) cell_head: [u32; G],
    /// Scratch: the particles, sorted by cell.
    cell_next: [u32; N],
    /// Skin of the list now held (0 after an overflow fallback), cm.
    held_skin: f64,
    /// Number of list builds, and of builds that overflowed a row and fell back to skin 0.
    pub(crate) builds: u64,
    pub(crate) fallbacks: u64,
    /// Cells per side of the last build.
    pub(crate) cells_per_side: usize,
}

/// Bits of a particle index in [`Neighbours::owners`]; the two above hold the pair type.
pub const OWNER_BITS: u32 = 30;
/// Mask of the particle index in an `owners` entry.
pub const OWNER_MASK: u32 = (1 << OWNER_BITS) - 1;

impl<const D: usize, const N: usize, const G: usize, const P: usize> Neighbours<D, N, G, P> {
    const INDEX_FITS: () = assert!(
        N <= OWNER_MASK as usize,
        "particle capacity must stay below 2^30"
    );

    pub const fn new() -> Self {
        #[allow(clippy::let_unit_value)]
        let () = Self::INDEX_FITS;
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
        }
    }

    /// Forget the list, so the next [`covers`](Self::covers) asks for a rebuild.
    pub fn invalidate(&mut self) {
        self.held_skin = -1.0;
    }

    /// Whether the list still holds every pair that can be in contact, given the per-axis
    /// range `[lo, hi]` of each particle's fixed-point displacement since the build and the
    /// coordinates `pos` now.
    ///
    /// For any common shift u, |d_ij(now) - d_ij(build)| <= |dr_i - u| + |dr_j - u|, so the
    /// list holds while 2 max_i |dr_i - u| < skin. With u the centre of the displacement
    /// box, the box's half-diagonal bounds every |dr_i - u| at no cost; only when that
    /// bound fails is the exact maximum computed (one more pass), which keeps a list
    /// about a third longer.
    pub fn covers(&self, lo: [i64; D], hi: [i64; D], unit: f64, pos: &[[u64; D]]) -> bool {
        if self.held_skin < 0.0 {
            return false;
        }
        if self.covers_by_box(lo, hi, unit) {
            return true;
        }
        let mut centre = [0i64; D];
        for a in 0..D {
            centre[a] = ((lo[a] as i128 + hi[a] as i128) / 2) as i64;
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
    fn covers_by_box(&self, lo: [i64; D], hi: [i64; D], unit: f64) -> bool {
        let mut half_diag_sq = 0.0;
        for a in 0..D {
            let half = ((hi[a] as i128 - lo[a] as i128) as f64) * 0.5 * unit;
            half_diag_sq += half * half;
        }
        // 2 |dr - u| <= skin, with a margin far above round-off.
        4.0 * half_diag_sq < self.held_skin * self.held_skin * 0.999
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
        let mut off = [0; D];
        for a in 0..D {
            off[a] = Torus::offset(q[a], self.reference[i][a]);
        }
        off
    }

    /// Rebuild the list for `pos[..len]` with the given skin. If the pair storage would
    /// overflow, the list is rebuilt with skin 0 (exact for these positions, so the next
    /// step rebuilds again) and `fallbacks` counts it. Returns the number of pairs listed,
    /// or the index of the particle at which even the touching pairs overflowed `P`.
    pub fn build(
        &mut self,
        pos: &[[u64; D]],
        species: &[u8],
        torus: &Torus,
        laws: &[[PairLaw; 2]; 2],
        max_reach: f64,
        skin: f64,
    ) -> Result<usize, usize> {
        self.builds += 1;
        match self.try_build(pos, species, torus, laws, max_reach, skin) {
            Ok(pairs) => Ok(pairs),
            Err(_) => {
                self.fallbacks += 1;
                let result = self.try_build(pos, species, torus, laws, max_reach, 0.0);
                if result.is_err() {
                    self.invalidate();
                }
                result
            }
        }
    }

    fn try_build(
        &mut self,
        pos: &[[u64; D]],
        species: &[u8],
        torus: &Torus,
        laws: &[[PairLaw; 2]; 2],
        max_reach: f64,
        skin: f64,
    ) -> Result<usize, usize> {
        let n = pos.len();
        let side = self.grid_side(torus.side, max_reach + skin);
        self.cells_per_side = side;
        // Counting sort of the particles by cell: afterwards `order` lists them cell by
        // cell (ascending index within a cell) and `cell_head[c]` is the end of cell c in it.
        self.sort_by_cell(pos, side);
        for i in 0..n {
            self.cell_next[self.row_end[i] as usize] = i as u32; // row_end: scratch until rebuilt
        }
        let mut cutoff_sq = [[0.0; 2]; 2];
        for a in 0..2 {
            for b in 0..2 {
                // In fixed-point units, to compare with squared unit offsets directly.
                let r = (laws[a][b].reach + skin) * torus.per_cm;
                cutoff_sq[a][b] = r * r;
            }
        }
        // Distinct neighbouring-cell offsets along one axis (a grid of 1 or 2 cells per side
        // must not visit the same cell twice).
        let stencil: &[usize] = match side {
            1 => &[0],
            2 => &[0, 1],
            _ => &[side - 1, 0, 1],
        };
        let wrap = |c: usize| if c >= side { c - side } else { c };
        let order = &self.cell_next;
        let heads = &self.cell_head;
        let mut end = 0usize;
        for i in 0..n {
            let qi = pos[i];
            let si = species[i] as usize;
            let start = end;
            let partners = &mut self.partners;
            // Cells first..=last (consecutive in the sorted order) as one run.
            let mut visit = |first: usize, last: usize| {
                let from = if first == 0 {
                    0
                } else {
                    heads[first - 1] as usize
                };
                let run = &order[from..heads[last] as usize];
                // Branch-free: every candidate is written, and kept only if it is a
                // partner j > i within the cutoff (the tests are as good as random).
                for &j in run {
                    let ju = j as usize;
                    let mut d_sq = 0.0;
                    for a in 0..D {
                        let d = Torus::offset(qi[a], pos[ju][a]) as f64;
                        d_sq += d * d;
                    }
                    let keep = (ju > i) & (d_sq < cutoff_sq[si][species[ju] as usize]);
                    partners[end.min(P - 1)] = j;
                    end += keep as usize;
                }
            };
            let hx = Torus::bin(qi[0], side);
            // Along x the three cells of a stencil row are one run unless the row wraps.
            let mut visit_row = |row: usize| {
                if side >= 3 && hx >= 1 && hx + 1 < side {
                    visit(row + hx - 1, row + hx + 1);
                } else {
                    for &o in stencil {
                        let c = row + wrap(hx + o);
                        visit(c, c);
                    }
                }
            };
            if D == 1 {
                visit_row(0);
            } else {
                let hy = Torus::bin(qi[D - 1], side);
                for &oy in stencil {
                    visit_row(side * wrap(hy + oy));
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
        self.reference[..n].copy_from_slice(pos);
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
