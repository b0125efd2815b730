//! `shaketray export --lammps-data FILE`: a state as a LAMMPS data file, from the checkpoint
//! of a run (`--from RUN`) or from a fresh start of the model flags (the 2D random
//! placement, the 1D block). Format in [`crate::lammps`].

use std::path::PathBuf;

use clap::Args;

use crate::dump::Tray;
use crate::failure::Failure;
use crate::files::write_atomic;
use crate::flags::ModelArgs;
use crate::lammps::{data_file, Masses};
use crate::setup::Setup;
use crate::simulate::state_of;

#[derive(Args, Debug, Clone)]
pub struct ExportArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Write the state as a LAMMPS data file (atom_style sphere, cgs; types 1 = L, 2 = S)
    #[arg(long, value_name = "FILE")]
    pub lammps_data: PathBuf,
    /// The state in this run folder's checkpoint.bin (an unfinished or stopped run);
    /// without it, the fresh start the model flags describe
    #[arg(long, value_name = "RUN")]
    pub from: Option<PathBuf>,
}

pub fn command(a: &ExportArgs) -> Result<(), Failure> {
    let (setup, snapshot, origin): (Setup, Option<Vec<u8>>, String) = match &a.from {
        Some(dir) => {
            if format!("{:?}", a.model) != format!("{:?}", ModelArgs::default()) {
                return Err(Failure::Usage(
                    "--from takes the setup from the run's checkpoint; drop the model flags".into(),
                ));
            }
            let c = crate::checkpoint::read(dir)?.ok_or_else(|| {
                Failure::Usage(format!(
                    "{} holds no checkpoint.bin (a finished run removes it; a run's dump, \
                     --dump lammps, keeps its states)",
                    dir.display()
                ))
            })?;
            let setup: Setup = c
                .arguments
                .get("setup")
                .cloned()
                .ok_or_else(|| Failure::Io("the checkpoint holds no setup".into()))
                .and_then(|v| {
                    serde_json::from_value(v)
                        .map_err(|e| Failure::Io(format!("the checkpoint's setup: {e}")))
                })?;
            let what = format!("the checkpoint in {}", dir.display());
            (setup, Some(c.saved.system), what)
        }
        None => {
            let setup = a.model.setup(2)?;
            let what = if setup.dimension == 2 {
                format!("the random placement of seed {}", setup.seed)
            } else {
                "the 1D block state".to_string()
            };
            (setup, None, what)
        }
    };
    let (step, particles) = state_of(&setup, snapshot.as_deref())?;
    let tray = Tray {
        dimension: setup.dimension,
        w: setup.w,
        d_l: setup.d_l,
        d_s: setup.d_s,
    };
    let masses = Masses {
        m_l: setup.m_l,
        m_s: setup.m_s,
    };
    write_atomic(
        &a.lammps_data,
        data_file(&tray, masses, step, &particles).as_bytes(),
    )?;
    println!(
        "{}: {} particles of {origin} at step {step} (t = {} s), W = {} cm",
        a.lammps_data.display(),
        particles.len(),
        crate::style::fmt_num(step as f64 * setup.dt),
        setup.w
    );
    Ok(())
}
