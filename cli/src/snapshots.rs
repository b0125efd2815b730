//! A run's snapshots: the particles at chosen times, as `snapshots/tNNNN.N.csv` and as
//! pictures in the paper's style.

use std::path::Path;

use serde::{Deserialize, Serialize};
use shaketray_kernel::Species;

use crate::events::Particle;
use crate::failure::Failure;
use crate::files::{read_csv, write_atomic};
use crate::plot::{Figure, Format, Snapshot};
use crate::setup::Setup;
use crate::style::fmt_t;

/// A snapshot written into a run folder: its time and its files, relative to the folder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SnapshotEntry {
    pub t: f64,
    pub csv: String,
    pub images: Vec<String>,
}

/// A snapshot figure of these particles under `setup`.
pub fn snapshot_of(setup: &Setup, particles: &[Particle], title: String) -> Snapshot {
    Snapshot {
        particles: particles.to_vec(),
        dimension: setup.dimension,
        w: setup.w,
        d_l: setup.d_l,
        d_s: setup.d_s,
        title,
    }
}

/// species (0 = L, 1 = S), x, y, diameter in cm, v_x, v_y in cm/s.
pub fn snapshot_csv(particles: &[Particle]) -> String {
    let mut s = String::from("species,x_cm,y_cm,diameter_cm,vx_cm_s,vy_cm_s\n");
    for p in particles {
        s.push_str(&format!(
            "{},{:.6},{:.6},{},{:.6},{:.6}\n",
            p.species.index(),
            p.pos[0],
            p.pos[1],
            p.diameter,
            p.vel[0],
            p.vel[1]
        ));
    }
    s
}

pub fn read_snapshot_csv(path: &Path) -> Result<Vec<Particle>, Failure> {
    let (_, rows) = read_csv(path)?;
    rows.iter()
        .map(|r| {
            let species = match r.first().copied() {
                Some(0.0) => Species::Large,
                Some(1.0) => Species::Small,
                _ => return Err(Failure::Io(format!("{}: bad species", path.display()))),
            };
            let col = |k: usize| r.get(k).copied().filter(|v| v.is_finite());
            Ok(Particle {
                species,
                diameter: col(3).unwrap_or(f64::NAN),
                pos: [col(1).unwrap_or(0.0), col(2).unwrap_or(0.0)],
                vel: [col(4).unwrap_or(0.0), col(5).unwrap_or(0.0)],
            })
        })
        .collect()
}

/// Write the snapshot of `particles` at `t` into `dir`'s `snapshots/`: the CSV and the
/// pictures in `formats`.
pub fn write(
    dir: &Path,
    setup: &Setup,
    formats: &[Format],
    t: f64,
    particles: &[Particle],
) -> Result<SnapshotEntry, Failure> {
    let name = format!("t{t:06.1}");
    let csv = snapshot_csv(particles);
    let rel = format!("snapshots/{name}.csv");
    write_atomic(&dir.join(&rel), csv.as_bytes())?;
    let fig = Figure::Snapshot(snapshot_of(setup, particles, format!("t = {} s", fmt_t(t))));
    let images = fig.save(&dir.join("snapshots").join(&name), formats)?;
    Ok(SnapshotEntry {
        t,
        csv: rel,
        images: images
            .iter()
            .map(|p| format!("snapshots/{}", p.file_name().unwrap().to_string_lossy()))
            .collect(),
    })
}
