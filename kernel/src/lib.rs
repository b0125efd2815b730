//! # shaketray-kernel
//!
//! A `no_std`, allocation-free simulation kernel for the binary granular mixture on a
//! horizontally oscillating tray of Fujii, Awazu and Nishimori ("Segregation pattern
//! reorientation of granular mixture on horizontally oscillating tray"): the 2D and 1D
//! discrete-element dynamics, the order parameter Phi and the 1D agglutination measure.
//!
//! Where each equation lives (see `ARCHITECTURE.md`):
//! - [`params`]: Table 1 defaults and validation; [`settings`]: the run's settings (skin,
//!   overlap limit, placement, 1D window), their defaults and validation; [`contact`]: Eq. 1 (gamma_ij) and Eqs. 3-4
//!   (contact force); [`tray`]: Eq. 5; [`system`]: the state; `integrator` and `forces`
//!   (internal): the step and Eq. 2;
//!   [`torus`]: fixed-point periodic space; `neighbours` (internal): cell and Verlet lists;
//!   [`placement`]: the random initial state; [`observables`]: Eqs. 6-7; [`meter`]: Eq. 8;
//!   [`clock`]: where a step's time goes;
//!   [`snapshot`]: the checkpoint format; [`hash`]: the state hash.
//!
//! ```
//! use shaketray_kernel::{Params, PlacementOptions, System};
//! let params = Params::paper_2d();
//! let counts = params.counts_for_area_fractions(0.05, 0.05).unwrap(); // 102 L + 407 S
//! let mut sys = Box::new(System::<2, 1024, 4096, 6144>::new());
//! sys.init_random(&params, counts, 1, &PlacementOptions::default()).unwrap();
//! sys.step(100).unwrap();
//! let mut scratch = [0u32; shaketray_kernel::order_parameter_scratch(40)];
//! let phi = sys.order_parameter(40, &mut scratch).unwrap();
//! assert!((-1.0..=1.0).contains(&phi));
//! ```
#![no_std]
// The one unsafe block is `System::new_boxed` (feature `alloc`), allowed where it stands.
#![deny(unsafe_code)]
#![warn(missing_debug_implementations)]
// `!(x > 0.0)` is deliberate throughout: unlike `x <= 0.0` it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Loops over the D axes index several [f64; D] arrays at once; an index reads best.
#![allow(clippy::needless_range_loop)]

#[cfg(feature = "alloc")]
extern crate alloc;

pub mod clock;
pub mod contact;
pub mod error;
mod forces;
pub mod hash;
mod integrator;
pub mod meter;
mod neighbours;
pub mod observables;
pub mod params;
pub mod placement;
pub mod rng;
pub mod settings;
mod slot;
pub mod snapshot;
pub mod system;
pub mod tiers;
pub mod torus;
pub mod tray;

pub use clock::{Clock, NoClock, Phase, PhaseTimes, Stopwatch};
pub use error::{Error, Field, SnapshotError};
pub use meter::AgglutinationMeter;
pub use observables::{order_parameter_of_field, order_parameter_scratch};
pub use params::{Counts, Params, Species, SpeciesParams};
pub use placement::{PlacementOptions, PlacementReport};
pub use settings::Settings;
pub use system::{Counters, ExplicitState, System, VELOCITY_FLOOR};
pub use tiers::Tier;
pub use torus::Torus;
