//! The system: fixed-capacity state (MODEL.md section 6), its setup and its readers; the
//! step is `integrator.rs`, the force loop `forces.rs`.

use crate::contact::PairLaw;
use crate::error::{Error, Field};
use crate::neighbours::Neighbours;
use crate::params::{Counts, Params, Species, LARGE, SMALL};
use crate::settings::Settings;
use crate::torus::{Spread, Torus, DRIFT_LIMIT};

/// Counters of work done, in the spirit of LAMMPS's end-of-run statistics.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Counters {
    /// Pairs in contact at the last force evaluation.
    pub contacts: u64,
    /// Pairs held in the neighbour list.
    pub listed_pairs: u64,
    /// Neighbour-list builds since initialisation.
    pub neighbour_builds: u64,
    /// Builds that overflowed the pair storage and fell back to an exact (skin 0) list.
    pub neighbour_fallbacks: u64,
    /// Largest pair overlap at the last force evaluation, cm.
    pub deepest_overlap: f64,
    /// Largest pair overlap at any force evaluation since initialisation, cm.
    pub deepest_overlap_seen: f64,
}

/// A state given by the caller: from a file, another program or another engine.
#[derive(Clone, Copy, Debug)]
pub struct ExplicitState<'a, const D: usize> {
    /// Species codes, as the C ABI and the snapshot store them: 0 = L, 1 = S
    /// ([`Species::code`]); any other value is refused with [`Error::SpeciesCode`].
    pub species: &'a [u8],
    /// Positions, cm; any finite value (wrapped into [0, W)).
    pub positions: &'a [[f64; D]],
    /// Velocities, cm/s.
    pub velocities: &'a [[f64; D]],
    /// Step count n (time is n dt).
    pub step: u64,
}

/// A binary granular mixture on the oscillating tray, in `D` = 1 or 2 dimensions, holding
/// up to `N` particles and a cell grid of up to `G` cells.
///
/// # Memory
/// `size_of::<System<D, N, G, P>>()` is `(32 D + 9) N + 4 G + 8 P` bytes plus about 400
/// bytes of parameters and counters (checked by a unit test). Per particle of capacity:
/// coordinates, velocity, carried force and neighbour reference (8 D B each), species
/// (1 B), cell link and row end (4 B each); per cell 4 B; per listed pair 8 B (partner and
/// owner). In 2D with `G = N` and `P = 6 N` (the paper's densest grid point lists about
/// 3 pairs per particle; a list that would overflow falls back to an exact one) that is
/// 125 B per particle.
///
/// # Validity when zeroed
/// All fields are integers, floats and bools, and an all-zero `System` is a valid empty,
/// uninitialised system (it answers [`Error::NotReady`] to stepping). Large systems can
/// therefore be created directly in zeroed heap or caller memory without passing through
/// the stack.
///
/// # Determinism
/// The force on particle i is the sum, in ascending order of partner index, of the contact
/// forces of its touching partners, then the tray friction. That order does not depend on
/// the cell grid, the neighbour skin or the rebuild schedule, so neither do the results.
/// Pair displacements are exact wrapping differences of fixed-point coordinates, so
/// translating every particle by the same fixed-point vector, or mirroring y -> -y, gives
/// bit-identical (translated or mirrored) trajectories.
pub struct System<const D: usize, const N: usize, const G: usize, const P: usize> {
    pub(crate) params: Params,
    pub(crate) torus: Torus,
    pub(crate) laws: [[PairLaw; 2]; 2],
    pub(crate) max_reach: f64,
    pub(crate) half_dt_over_mass: [f64; 2],
    /// The neighbour skin in use, cm: `skin_setting`, or the automatic one of the params.
    pub(crate) skin: f64,
    /// The skin the caller set, cm; 0 = automatic ([`DEFAULT_SKIN_FRACTION`] of D_max).
    pub(crate) skin_setting: f64,
    pub(crate) overlap_limit: f64,
    /// Largest move per step and axis, in drift quanta (see [`MAX_MOVE`]).
    pub(crate) max_move: f64,
    /// A step's move is rounded to a whole number of drift quanta of 2^`drift_shift`
    /// fixed-point units, the smallest power of two that keeps the largest move below 2^51
    /// quanta (so the rounding is exact in f64); `dt_per_quantum` is dt in quanta per cm/s.
    pub(crate) drift_shift: u32,
    pub(crate) dt_per_quantum: f64,
    /// One drift quantum, cm.
    pub(crate) quantum_cm: f64,
    pub(crate) len: usize,
    pub(crate) step: u64,
    pub(crate) ready: bool,
    pub(crate) species: [u8; N],
    pub(crate) pos: [[u64; D]; N],
    pub(crate) vel: [[f64; D]; N],
    pub(crate) force: [[f64; D]; N],
    pub(crate) nbr: Neighbours<D, N, G, P>,
    pub(crate) counters: Counters,
}

impl<const D: usize, const N: usize, const G: usize, const P: usize> System<D, N, G, P> {
    const DIMENSION_OK: () = assert!(D == 1 || D == 2, "shaketray supports 1D and 2D systems");

    /// The particle capacity `N`.
    pub const CAPACITY: usize = N;
    /// The cell-grid capacity `G`.
    pub const GRID_CAPACITY: usize = G;
    /// The neighbour-pair capacity `P`.
    pub const PAIR_CAPACITY: usize = P;

    /// An empty, uninitialised system, made directly in zeroed heap memory (feature
    /// `alloc`), so that a system of any capacity never passes through the stack. The
    /// same system as [`System::new`] (whose value is all zero bytes: see "Validity when
    /// zeroed" above; `kernel/tests/boxed.rs` checks it).
    #[cfg(feature = "alloc")]
    #[allow(unsafe_code)]
    pub fn new_boxed() -> alloc::boxed::Box<Self> {
        #[allow(clippy::let_unit_value)]
        let () = Self::DIMENSION_OK;
        let layout = core::alloc::Layout::new::<Self>();
        // SAFETY: the layout is not zero-sized (a `System` holds its `Params` whatever
        // N, G and P are); a null pointer is handed to `handle_alloc_error`; otherwise the
        // block is zeroed, of this layout and owned by nobody else, and an all-zero
        // `System` is a valid empty system (integers, floats and bools only), so the Box
        // owns a valid value and frees it with the same layout.
        unsafe {
            let memory = alloc::alloc::alloc_zeroed(layout).cast::<Self>();
            if memory.is_null() {
                alloc::alloc::handle_alloc_error(layout);
            }
            alloc::boxed::Box::from_raw(memory)
        }
    }

    /// An empty, uninitialised system (all zero).
    pub const fn new() -> Self {
        #[allow(clippy::let_unit_value)]
        let () = Self::DIMENSION_OK;
        System {
            params: Params {
                box_size: 0.0,
                dt: 0.0,
                stiffness: 0.0,
                amplitude: 0.0,
                frequency: 0.0,
                species: [crate::params::SpeciesParams {
                    mass: 0.0,
                    diameter: 0.0,
                    tray_friction: 0.0,
                }; 2],
                restitution: [[0.0; 2]; 2],
            },
            torus: Torus {
                side: 0.0,
                unit: 0.0,
                per_cm: 0.0,
            },
            laws: [[PairLaw {
                reach: 0.0,
                reach_sq: 0.0,
                damping: 0.0,
                max_overlap: 0.0,
            }; 2]; 2],
            max_reach: 0.0,
            half_dt_over_mass: [0.0; 2],
            skin: 0.0,
            skin_setting: 0.0,
            overlap_limit: 0.0,
            max_move: 0.0,
            drift_shift: 0,
            dt_per_quantum: 0.0,
            quantum_cm: 0.0,
            len: 0,
            step: 0,
            ready: false,
            species: [0; N],
            pos: [[0; D]; N],
            vel: [[0.0; D]; N],
            force: [[0.0; D]; N],
            nbr: Neighbours::new(),
            counters: Counters {
                contacts: 0,
                listed_pairs: 0,
                neighbour_builds: 0,
                neighbour_fallbacks: 0,
                deepest_overlap: 0.0,
                deepest_overlap_seen: 0.0,
            },
        }
    }

    /// Refuse `params` that do not validate, a skin set for this system that is too large
    /// for their box, and `len` past the capacity N. Changes nothing: the `init_*` calls
    /// check with it before they overwrite the state.
    pub(crate) fn admit(&self, params: &Params, len: usize) -> Result<(), Error> {
        params.validate()?;
        Settings::check_skin(self.skin_setting, Some(params))?;
        if len > N {
            return Err(Error::CapacityExceeded {
                requested: len,
                capacity: N,
            });
        }
        Ok(())
    }

    /// Set up everything derived from `params` (Eq. 1's gamma_ij once), which the caller
    /// has admitted ([`admit`](Self::admit), or the snapshot header's own checks). Leaves
    /// the system holding `len` particles still to be written, not ready.
    pub(crate) fn configure(&mut self, params: &Params, len: usize) {
        debug_assert!(self.admit(params, len).is_ok());
        self.ready = false;
        self.len = 0;
        self.params = *params;
        self.torus = Torus::new(params.box_size);
        let gamma = params.damping_matrix();
        for a in 0..2 {
            for b in 0..2 {
                let (da, db) = (params.species[a].diameter, params.species[b].diameter);
                let reach = 0.5 * (da + db);
                self.laws[a][b] = PairLaw {
                    reach,
                    reach_sq: reach * reach,
                    damping: gamma[a][b],
                    max_overlap: 0.0,
                };
            }
        }
        if !(self.overlap_limit > 0.0) {
            self.overlap_limit = DEFAULT_OVERLAP_LIMIT;
        }
        self.apply_overlap_limit();
        self.max_reach = params.max_diameter();
        // MAX_MOVE of the shortest contact distance, in units (< W/4: far inside an i64),
        // then in drift quanta.
        let shortest_reach = libm::fmin(params.species[0].diameter, params.species[1].diameter);
        let max_units = libm::floor(MAX_MOVE * shortest_reach * self.torus.per_cm);
        self.drift_shift = 0;
        while max_units * libm::ldexp(1.0, -(self.drift_shift as i32)) >= DRIFT_LIMIT {
            self.drift_shift += 1;
        }
        let per_quantum = libm::ldexp(1.0, -(self.drift_shift as i32));
        self.max_move = libm::floor(max_units * per_quantum);
        self.dt_per_quantum = params.dt * self.torus.per_cm * per_quantum;
        self.quantum_cm = self.torus.unit * libm::ldexp(1.0, self.drift_shift as i32);
        for s in [LARGE, SMALL] {
            self.half_dt_over_mass[s] = 0.5 * params.dt / params.species[s].mass;
        }
        // Derived again from these params at every init (not kept from earlier ones).
        self.skin = self.skin_settings().skin_for(params);
        self.step = 0;
        self.counters = Counters::default();
        self.nbr.reset_counts();
        self.nbr.invalidate();
        self.len = len;
    }

    /// Set each pair's deepest allowed overlap: `overlap_limit` times its contact distance.
    pub(crate) fn apply_overlap_limit(&mut self) {
        for row in self.laws.iter_mut() {
            for law in row.iter_mut() {
                law.max_overlap = self.overlap_limit * law.reach;
            }
        }
    }

    /// Load an explicit state.
    ///
    /// A refused argument (lengths that differ, parameters that do not validate, more
    /// particles than N, a value that is not finite) changes nothing. A state refused once
    /// loaded (pairs overlapping past the limit, contacts past the pair capacity, forces
    /// that overflow) leaves the system empty and not ready.
    pub fn init_explicit(
        &mut self,
        params: &Params,
        state: &ExplicitState<'_, D>,
    ) -> Result<(), Error> {
        let n = state.species.len();
        if state.positions.len() != n || state.velocities.len() != n {
            return Err(Error::LengthMismatch {
                species: n,
                positions: state.positions.len(),
                velocities: state.velocities.len(),
            });
        }
        self.admit(params, n)?;
        for (i, ((&code, x), v)) in state
            .species
            .iter()
            .zip(state.positions)
            .zip(state.velocities)
            .enumerate()
        {
            if Species::from_code(code).is_none() {
                return Err(Error::SpeciesCode { index: i, code });
            }
            if x.iter().any(|c| !c.is_finite()) {
                return Err(Error::StateNotFinite {
                    field: Field::Position,
                    index: i,
                });
            }
            if v.iter().any(|c| !c.is_finite()) {
                return Err(Error::StateNotFinite {
                    field: Field::Velocity,
                    index: i,
                });
            }
        }
        // Everything is checked: from here on the system is overwritten.
        self.configure(params, n);
        for i in 0..n {
            for a in 0..D {
                self.pos[i][a] = self.torus.coordinate(state.positions[i][a]);
                self.vel[i][a] = flush_tiny(state.velocities[i][a]);
            }
            self.species[i] = state.species[i];
        }
        self.step = state.step;
        self.start()
    }

    /// The 1D unmixed block state (MODEL.md section 4): L centres one D_L apart from x = 0,
    /// S particles spread evenly over the rest of the line, all at rest. L particles are
    /// numbered 0..N_L along the block, S particles after them.
    ///
    /// A refusal (a 2D system, parameters that do not validate, more particles than N, a
    /// block that does not fit on the line) changes nothing; a block whose first force
    /// evaluation fails leaves the system empty and not ready.
    pub fn init_block(&mut self, params: &Params, counts: Counts) -> Result<(), Error> {
        if D != 1 {
            return Err(Error::WrongDimension { needs: 1, have: D });
        }
        self.admit(params, counts.total())?;
        let d_l = params.species[LARGE].diameter;
        let d_s = params.species[SMALL].diameter;
        let w = params.box_size;
        let (first_free, free) = if counts.large == 0 {
            (0.0, w)
        } else {
            let block = (counts.large - 1) as f64 * d_l + d_l;
            (block - 0.5 * d_l, w - block)
        };
        let spacing = if counts.small == 0 {
            d_s
        } else {
            free / counts.small as f64
        };
        // S-S spacing must be at least D_S and each S must clear the L block's ends by
        // (D_L + D_S)/2, i.e. spacing/2 >= D_S/2 at either end.
        if spacing < d_s || free < 0.0 {
            let needed = counts.large as f64 * d_l + counts.small as f64 * d_s;
            return Err(Error::BlockDoesNotFit {
                needed,
                box_size: w,
            });
        }
        // Everything is checked: from here on the system is overwritten.
        self.configure(params, counts.total());
        for i in 0..counts.large {
            self.species[i] = Species::Large as u8;
            self.pos[i][0] = self.torus.coordinate(i as f64 * d_l);
            self.vel[i][0] = 0.0;
        }
        for k in 0..counts.small {
            let i = counts.large + k;
            self.species[i] = Species::Small as u8;
            self.pos[i][0] = self
                .torus
                .coordinate(first_free + (k as f64 + 0.5) * spacing);
            self.vel[i][0] = 0.0;
        }
        self.start()
    }

    /// Build the neighbour list and the carried force F(r_n, v_n, t_n); become ready.
    pub(crate) fn start(&mut self) -> Result<(), Error> {
        self.rebuild()?;
        self.force[..self.len].fill([0.0; D]);
        self.refresh_near();
        match self.compute_forces() {
            Ok(()) => {
                self.add_friction();
                // A non-finite start (e.g. a tray speed 2 pi A nu that overflows) is refused
                // here rather than carried into the first step as a ready state.
                let bad = (0..self.len).find(|&i| !self.force[i].iter().all(|f| f.is_finite()));
                if let Some(particle) = bad {
                    self.len = 0;
                    return Err(Error::NonFinite {
                        step: self.step,
                        particle,
                    });
                }
                self.ready = true;
                Ok(())
            }
            Err(e) => {
                self.len = 0;
                Err(e)
            }
        }
    }

    pub(crate) fn rebuild(&mut self) -> Result<(), Error> {
        let n = self.len;
        match self.nbr.build(
            &self.pos,
            &self.species[..n],
            &self.torus,
            &self.laws,
            self.max_reach,
            self.skin,
        ) {
            Ok(pairs) => {
                self.counters.listed_pairs = pairs as u64;
                self.counters.neighbour_builds = self.nbr.builds();
                self.counters.neighbour_fallbacks = self.nbr.fallbacks();
                Ok(())
            }
            Err(particle) => Err(Error::Crowded {
                step: self.step,
                particle,
            }),
        }
    }

    /// Filter the near list (pairs within reach + a margin of `NEAR_FRACTION` of the larger
    /// diameter, at most half the skin) from the neighbour list.
    pub(crate) fn filter_near(&mut self) {
        let margin = libm::fmin(NEAR_FRACTION * self.max_reach, 0.5 * self.nbr.held_skin());
        let mut near_sq = [0.0; 4];
        for (t, law) in self.laws.iter().flatten().enumerate() {
            near_sq[t] = Spread::<D>::within_sq(law.reach + margin, self.torus.per_cm);
        }
        self.nbr.filter_near(&self.pos, self.len, &near_sq, margin);
    }

    /// Set the neighbour-list skin, cm (default 0: automatic, 0.35 D_max). Results do not
    /// depend on it; only speed does. A value that is not finite, is negative, or (once the
    /// system holds params) exceeds [`Params::max_neighbour_skin`] is refused and changes
    /// nothing; the `init_*` calls refuse params whose box is too small for a skin set
    /// here. It is kept for every later state; 0 goes back to the automatic skin.
    pub fn set_neighbour_skin(&mut self, skin: f64) -> Result<(), Error> {
        let configured = self.params.box_size > 0.0;
        Settings::check_skin(skin, configured.then_some(&self.params))?;
        self.skin_setting = skin;
        if configured {
            self.skin = self.skin_settings().skin_for(&self.params);
        }
        self.nbr.invalidate();
        Ok(())
    }

    /// The settings that decide the skin (only `neighbour_skin` is read).
    fn skin_settings(&self) -> Settings {
        Settings {
            neighbour_skin: self.skin_setting,
            ..Settings::default()
        }
    }

    /// Set the deepest pair overlap a step accepts, as a fraction of the pair's contact
    /// distance (D_i + D_j)/2 (default [`DEFAULT_OVERLAP_LIMIT`]; the smaller radius is 0.5
    /// for equal sizes, 1/3 for L-S). A deeper overlap stops the run with
    /// [`Error::DeepOverlap`]. Results do not depend on it unless it triggers. Values
    /// outside (0, 1) are refused.
    pub fn set_overlap_limit(&mut self, fraction_of_contact: f64) -> Result<(), Error> {
        Settings::check_overlap_limit(fraction_of_contact)?;
        self.overlap_limit = fraction_of_contact;
        self.apply_overlap_limit();
        Ok(())
    }

    /// The overlap limit in use, as a fraction of the contact distance.
    pub fn overlap_limit(&self) -> f64 {
        self.overlap_limit
    }

    /// The neighbour skin in use, cm.
    pub fn neighbour_skin(&self) -> f64 {
        self.skin
    }

    /// The skin set with [`set_neighbour_skin`](Self::set_neighbour_skin), cm (0:
    /// automatic).
    pub fn neighbour_skin_setting(&self) -> f64 {
        self.skin_setting
    }

    /// Whether the system holds a state it can step.
    pub fn is_ready(&self) -> bool {
        self.ready
    }
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.len
    }
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Step count n.
    pub fn step_count(&self) -> u64 {
        self.step
    }
    /// Simulated time t = n dt, s.
    pub fn time(&self) -> f64 {
        self.step as f64 * self.params.dt
    }
    /// The validated parameters in use.
    pub fn params(&self) -> &Params {
        &self.params
    }
    /// The periodic box.
    pub fn torus(&self) -> &Torus {
        &self.torus
    }
    /// Work counters.
    pub fn counters(&self) -> Counters {
        self.counters
    }
    /// Species of particle i, or `None` past `len()` (as `slice::get`).
    pub fn species(&self, i: usize) -> Option<Species> {
        let code = *self.species[..self.len].get(i)?;
        Some(if code == Species::Large as u8 {
            Species::Large
        } else {
            Species::Small
        })
    }
    /// Species codes (0 = L, 1 = S) of all particles.
    pub fn species_codes(&self) -> &[u8] {
        &self.species[..self.len]
    }
    /// Fixed-point coordinates of all particles.
    pub fn coordinates(&self) -> &[[u64; D]] {
        &self.pos[..self.len]
    }
    /// Position of particle i in [0, W)^D, cm, or `None` past `len()`.
    pub fn position(&self, i: usize) -> Option<[f64; D]> {
        let q = self.pos[..self.len].get(i)?;
        Some(q.map(|c| self.torus.position(c)))
    }
    /// Velocities of all particles, cm/s.
    pub fn velocities(&self) -> &[[f64; D]] {
        &self.vel[..self.len]
    }
    /// Velocity of particle i, cm/s, or `None` past `len()`.
    pub fn velocity(&self, i: usize) -> Option<[f64; D]> {
        self.vel[..self.len].get(i).copied()
    }
    /// Force carried into the next step (computed from the half-step velocity), dyn.
    pub fn forces(&self) -> &[[f64; D]] {
        &self.force[..self.len]
    }
    /// Number of particles of each species.
    pub fn counts(&self) -> Counts {
        let large = self.species[..self.len]
            .iter()
            .filter(|&&s| s == Species::Large as u8)
            .count();
        Counts {
            large,
            small: self.len - large,
        }
    }
}

impl<const D: usize, const N: usize, const G: usize, const P: usize> core::fmt::Debug
    for System<D, N, G, P>
{
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("System")
            .field("dimension", &D)
            .field("capacity", &N)
            .field("len", &self.len)
            .field("step", &self.step)
            .field("ready", &self.ready)
            .field("params", &self.params)
            .field("skin", &self.skin)
            .field("counters", &self.counters)
            .finish_non_exhaustive()
    }
}

/// The velocity floor, cm/s: after every half kick, and when a state is loaded, a velocity
/// component whose magnitude is below it is set to exactly +0 (MODEL.md section 6).
///
/// Without it, a particle that no force pushes along y keeps a v_y decaying as
/// exp(-mu t / m) until it is subnormal (about 18 s after its last contact for S), and the
/// settled state of a parallel-stripe run computes on subnormal numbers, 5-6x slower per
/// step on common CPUs. The rule is the same on every target and needs no FPU mode.
///
/// It is physically void: a velocity below the floor moves a particle by 1e-104 cm a step
/// at dt = 1e-4 s, 1e-87 of a drift quantum (3.5e-17 cm at W = 40), and a drift rounds
/// every move below half a quantum (v < 1.7e-13 cm/s at the defaults) to no move at all.
/// And it keeps the step normal: every stored velocity is 0 or at least 1e-100 in
/// magnitude, so each product the step forms from one (v dt, mu v, gamma_ij (v_i - v_j),
/// (dt/2m) F) stays above 1e-100 times the coefficient, times 2^-52 where a difference of
/// two such values comes first: normal (>= 2.2e-308) whenever the coefficients mu_i,
/// gamma_ij, k, dt/(2 m_i) and the time step in drift quanta lie within [1e-60, 1e60],
/// which the paper's values and any physical choice do by far. `NaN` and infinities pass
/// through unchanged, so non-finite states are still detected.
pub const VELOCITY_FLOOR: f64 = 1e-100;

/// [`VELOCITY_FLOOR`]'s rule: `v`, or +0 where |v| is below the floor (-0 included).
#[inline(always)]
pub(crate) fn flush_tiny(v: f64) -> f64 {
    if libm::fabs(v) < VELOCITY_FLOOR {
        0.0
    } else {
        v
    }
}

pub use crate::settings::{DEFAULT_OVERLAP_LIMIT, DEFAULT_SKIN_FRACTION};

/// Largest move of a particle in one step, as a fraction of the shortest contact
/// distance (0.05 cm at the paper's sizes: 500 cm/s at dt = 1e-4, four times the tray's
/// peak speed). With the overlap limit above, no pair can jump through each other
/// between two steps unseen.
pub const MAX_MOVE: f64 = 0.1;

/// Margin of the near list (the pairs the force loop tests every step) as a fraction of
/// the larger diameter (at most half the skin): the list is filtered again from the
/// neighbour list once pair distances may have shrunk by that much. Measured optimum
/// (cachegrind, paper default state): 0.1; 0.075 and 0.13 cost about 1% more.
pub const NEAR_FRACTION: f64 = 0.1;

impl<const D: usize, const N: usize, const G: usize, const P: usize> Default
    for System<D, N, G, P>
{
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests;

/// `new_boxed` hands out zeroed memory as a `System`, which is only right because every
/// field of the empty system, `System::new()`, is all zero bytes. Read field by field (the
/// padding between them is never read: it holds no value).
#[cfg(test)]
#[allow(unsafe_code)]
mod zero_bytes;
