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

const NONE: u32 = u32::MAX;

/// Fixed-capacity cell list and Verlet list for up to `N` particles in up to `G` cells,
/// holding up to `P` pairs.
pub struct Neighbours<const D: usize, const N: usize, const G: usize, const P: usize> {
    /// All rows, back to back: row i is `partners[row_end[i-1]..row_end[i]]`.
    pub(crate) partners: [u32; P],
    pub(crate) row_end: [u32; N],
    /// Coordinates when the list was built.
    reference: [[u64; D]; N],
    /// Scratch: head of each cell's linked list (also lent to the order parameter).
    pub(crate) cell_head: [u32; G],
    /// Scratch: next particle in the same cell.
    cell_next: [u32; N],
    /// Skin of the list now held (0 after an overflow fallback), cm.
    held_skin: f64,
    /// Number of list builds, and of builds that overflowed a row and fell back to skin 0.
    pub(crate) builds: u64,
    pub(crate) fallbacks: u64,
    /// Cells per side of the last build.
    pub(crate) cells_per_side: usize,
}

impl<const D: usize, const N: usize, const G: usize, const P: usize> Neighbours<D, N, G, P> {
    pub const fn new() -> Self {
        Neighbours {
            partners: [0; P],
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
    /// range `[lo, hi]` of each particle's fixed-point displacement since the build.
    ///
    /// For any common shift u, |d_ij(now) - d_ij(build)| <= |dr_i - u| + |dr_j - u|; with u
    /// the centre of the displacement box, each term is at most the box's half-diagonal.
    pub fn covers(&self, lo: [i64; D], hi: [i64; D], unit: f64) -> bool {
        if self.held_skin < 0.0 {
            return false;
        }
        let mut half_diag_sq = 0.0;
        for a in 0..D {
            let half = ((hi[a] as i128 - lo[a] as i128) as f64) * 0.5 * unit;
            half_diag_sq += half * half;
        }
        // 2 |dr - u| <= skin, with a margin far above round-off.
        4.0 * half_diag_sq < self.held_skin * self.held_skin * 0.999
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
        let cells = side.pow(D as u32);
        for head in self.cell_head[..cells].iter_mut() {
            *head = NONE;
        }
        for (i, q) in pos.iter().enumerate() {
            let c = cell_of(q, side);
            self.cell_next[i] = self.cell_head[c];
            self.cell_head[c] = i as u32;
        }
        let mut cutoff_sq = [[0.0; 2]; 2];
        for a in 0..2 {
            for b in 0..2 {
                let r = laws[a][b].reach + skin;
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
        let mut end = 0usize;
        for i in 0..n {
            let qi = pos[i];
            let si = species[i] as usize;
            let mut home = [0usize; D];
            for a in 0..D {
                home[a] = Torus::bin(qi[a], side);
            }
            let start = end;
            let mut overflow = false;
            let heads = &self.cell_head;
            let next = &self.cell_next;
            let partners = &mut self.partners;
            let mut visit = |c: usize| {
                let mut j = heads[c];
                while j != NONE {
                    let ju = j as usize;
                    if ju > i {
                        let mut d_sq = 0.0;
                        for a in 0..D {
                            let d = torus.displacement(qi[a], pos[ju][a]);
                            d_sq += d * d;
                        }
                        if d_sq < cutoff_sq[si][species[ju] as usize] {
                            if end == P {
                                overflow = true;
                            } else {
                                partners[end] = j;
                                end += 1;
                            }
                        }
                    }
                    j = next[ju];
                }
            };
            if D == 1 {
                for &o in stencil {
                    visit((home[0] + o) % side);
                }
            } else {
                for &oy in stencil {
                    let cy = (home[1] + oy) % side;
                    for &ox in stencil {
                        visit((home[0] + ox) % side + side * cy);
                    }
                }
            }
            if overflow {
                return Err(i);
            }
            sort_ascending(&mut self.partners[start..end]);
            self.row_end[i] = end as u32;
        }
        let pairs = end;
        self.reference[..n].copy_from_slice(pos);
        self.held_skin = skin;
        Ok(pairs)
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
