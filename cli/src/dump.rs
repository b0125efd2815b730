//! `run --dump lammps,xyz,vtk`: the particles every `--dump-every` seconds, in files that
//! the tools of the field open as a trajectory.
//!
//! - `dump.lammpstrj`: LAMMPS `dump custom` text, one frame per dump (`ITEM: TIMESTEP`,
//!   `ITEM: NUMBER OF ATOMS`, `ITEM: BOX BOUNDS pp pp pp`, then `ITEM: ATOMS id type x y z vx
//!   vy vz radius`). Read by OVITO, by LAMMPS's `read_dump` and `rerun`, and by
//!   `shaketray run --from-lammps` (its last frame).
//! - `particles.xyz`: extended XYZ as OVITO and ASE read it, one frame per dump, with
//!   `Lattice=`, `Properties=species:S:1:pos:R:3:velo:R:3:radius:R:1:Z:I:1`, `pbc="T T F"`,
//!   `Time=` and `Step=`. The `Z` column is 0 (ASE's dummy element X): ASE takes the
//!   species names for chemical symbols, and `L` is none, so without a `Z` column it
//!   refuses the file; OVITO keeps the species as particle types `L` and `S`.
//! - `vtk/frame_NNNNN.vtp` (VTK XML PolyData: the particles as points and vertex cells, with
//!   `radius`, `species` (0 = L, 1 = S), `id` and `velocity` as point data) and
//!   `particles.pvd`, the collection ParaView opens as a time series.
//!
//! Units are the model's (cm, s, cm/s); ids are 1-based particle indices (the kernel's
//! order), types 1 = L and 2 = S (as in `tests/lammps`). Positions are in [0, W). The 2D
//! tray lies in the plane z = 0; the box is D_max thick in z (non-periodic there in XYZ,
//! `pp` in the LAMMPS box as a 2D LAMMPS run has it). A 1D run has y = 0 and v_y = 0, a box
//! D_max high in y as in z, and boundaries `pp ff ff` / `pbc="T F F"`. Floats are printed
//! in their shortest form that reads back to the same bits.

use std::fs;
use std::io::{Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use shaketray_kernel::Species;

use crate::events::Particle;
use crate::failure::Failure;
use crate::files::{create_dir, write_atomic};

/// A dump format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, clap::ValueEnum)]
pub enum DumpFormat {
    /// LAMMPS dump custom text, dump.lammpstrj
    Lammps,
    /// Extended XYZ, particles.xyz
    Xyz,
    /// VTK XML PolyData, vtk/frame_NNNNN.vtp, and particles.pvd
    Vtk,
}

impl DumpFormat {
    pub fn name(self) -> &'static str {
        match self {
            DumpFormat::Lammps => "lammps",
            DumpFormat::Xyz => "xyz",
            DumpFormat::Vtk => "vtk",
        }
    }
}

pub const LAMMPS_FILE: &str = "dump.lammpstrj";
pub const XYZ_FILE: &str = "particles.xyz";
pub const PVD_FILE: &str = "particles.pvd";
pub const VTK_DIR: &str = "vtk";

/// What the files need to know of the tray.
#[derive(Clone, Copy, Debug)]
pub struct Tray {
    pub dimension: u8,
    pub w: f64,
    pub d_l: f64,
    pub d_s: f64,
}

impl Tray {
    /// The box's thickness in the directions the particles do not move in.
    fn thickness(&self) -> f64 {
        self.d_l.max(self.d_s)
    }
}

/// The shortest decimal text that reads back to the same bits (plain or with an exponent).
pub fn num(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || (1e-5..1e16).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

fn type_of(s: Species) -> u8 {
    s.index() as u8 + 1
}

/// One frame of `dump.lammpstrj`.
pub fn lammps_frame(tray: &Tray, step: u64, particles: &[Particle]) -> String {
    let h = num(tray.thickness() / 2.0);
    let (flags, y) = if tray.dimension == 1 {
        ("pp ff ff", format!("-{h} {h}"))
    } else {
        ("pp pp pp", format!("0 {}", num(tray.w)))
    };
    let mut s = format!(
        "ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{}\nITEM: BOX BOUNDS {flags}\n0 {}\n{y}\n-{h} {h}\n\
         ITEM: ATOMS id type x y z vx vy vz radius\n",
        particles.len(),
        num(tray.w)
    );
    for (i, p) in particles.iter().enumerate() {
        s.push_str(&format!(
            "{} {} {} {} 0 {} {} 0 {}\n",
            i + 1,
            type_of(p.species),
            num(p.pos[0]),
            num(p.pos[1]),
            num(p.vel[0]),
            num(p.vel[1]),
            num(p.diameter / 2.0)
        ));
    }
    s
}

/// One frame of `particles.xyz`.
pub fn xyz_frame(tray: &Tray, step: u64, t: f64, particles: &[Particle]) -> String {
    let (w, th) = (num(tray.w), num(tray.thickness()));
    let (b, pbc) = if tray.dimension == 1 {
        (th.clone(), "T F F")
    } else {
        (w.clone(), "T T F")
    };
    let mut s = format!(
        "{}\nLattice=\"{w} 0 0 0 {b} 0 0 0 {th}\" \
         Properties=species:S:1:pos:R:3:velo:R:3:radius:R:1:Z:I:1 pbc=\"{pbc}\" Time={} Step={step}\n",
        particles.len(),
        num(t)
    );
    for p in particles {
        s.push_str(&format!(
            "{} {} {} 0 {} {} 0 {} 0\n",
            match p.species {
                Species::Large => "L",
                Species::Small => "S",
            },
            num(p.pos[0]),
            num(p.pos[1]),
            num(p.vel[0]),
            num(p.vel[1]),
            num(p.diameter / 2.0)
        ));
    }
    s
}

/// One `.vtp` file: the particles as points (and vertex cells, so that ParaView draws them
/// without a filter), radius, species, id and velocity as point data.
pub fn vtp_file(particles: &[Particle]) -> String {
    let n = particles.len();
    let join = |f: &dyn Fn(usize, &Particle) -> String| {
        particles
            .iter()
            .enumerate()
            .map(|(i, p)| f(i, p))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let array = |ty: &str, name: &str, comps: usize, body: String| {
        let comps = if comps > 1 {
            format!(" NumberOfComponents=\"{comps}\"")
        } else {
            String::new()
        };
        format!(
            "        <DataArray type=\"{ty}\" Name=\"{name}\"{comps} format=\"ascii\">\n          {body}\n        </DataArray>\n"
        )
    };
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <PolyData>\n",
    );
    s.push_str(&format!(
        "    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n"
    ));
    s.push_str("      <PointData Scalars=\"radius\" Vectors=\"velocity\">\n");
    s.push_str(&array(
        "Float64",
        "radius",
        1,
        join(&|_, p| num(p.diameter / 2.0)),
    ));
    s.push_str(&array(
        "Int32",
        "species",
        1,
        join(&|_, p| p.species.index().to_string()),
    ));
    s.push_str(&array("Int64", "id", 1, join(&|i, _| (i + 1).to_string())));
    s.push_str(&array(
        "Float64",
        "velocity",
        3,
        join(&|_, p| format!("{} {} 0", num(p.vel[0]), num(p.vel[1]))),
    ));
    s.push_str("      </PointData>\n      <Points>\n");
    // Named "Points", as ParaView writes it (OVITO takes an array of that name for the
    // positions).
    s.push_str(&array(
        "Float64",
        "Points",
        3,
        join(&|_, p| format!("{} {} 0", num(p.pos[0]), num(p.pos[1]))),
    ));
    s.push_str("      </Points>\n      <Verts>\n");
    s.push_str(&array(
        "Int64",
        "connectivity",
        1,
        join(&|i, _| i.to_string()),
    ));
    s.push_str(&array(
        "Int64",
        "offsets",
        1,
        join(&|i, _| (i + 1).to_string()),
    ));
    s.push_str("      </Verts>\n    </Piece>\n  </PolyData>\n</VTKFile>\n");
    s
}

/// `particles.pvd`: the frames written so far, (time, file relative to the run folder).
pub fn pvd_file(frames: &[(f64, String)]) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (t, file) in frames {
        s.push_str(&format!(
            "    <DataSet timestep=\"{}\" group=\"\" part=\"0\" file=\"{file}\"/>\n",
            num(*t)
        ));
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    s
}

fn vtp_name(index: usize) -> String {
    format!("{VTK_DIR}/frame_{index:05}.vtp")
}

/// The dump files of a run, written as it goes. `lammps` and `xyz` are appended to, frame
/// by frame; each `.vtp` appears whole (atomically), and so does the `.pvd` listing it.
pub struct Dumps {
    dir: PathBuf,
    tray: Tray,
    formats: Vec<DumpFormat>,
    streams: Vec<(DumpFormat, fs::File)>,
    vtk_frames: Vec<(f64, String)>,
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> Failure + '_ {
    move |e| Failure::Io(format!("{}: {e}", path.display()))
}

impl Dumps {
    /// Dumps into `dir`. `continue_at`: the step of the checkpoint a resumed run continues
    /// from, and the number of frames written up to it: those must be there (else nothing
    /// is changed), and the frames after it, written before the run was stopped, are cut
    /// off. None: a new run (old dump files are replaced).
    pub fn open(
        dir: &Path,
        tray: Tray,
        formats: &[DumpFormat],
        dt: f64,
        continue_at: Option<(u64, usize)>,
    ) -> Result<Dumps, Failure> {
        let mut formats = formats.to_vec();
        formats.sort_unstable();
        formats.dedup();
        let refuse = |path: &Path, what: String| {
            Failure::Io(format!(
                "cannot resume: {} {what}; nothing was changed (delete the checkpoint to start \
                 the run over)",
                path.display()
            ))
        };
        // First every check, then the changes.
        let mut cuts: Vec<(DumpFormat, PathBuf, Option<usize>)> = Vec::new();
        let mut vtk_frames = Vec::new();
        for &f in &formats {
            let path = dir.join(match f {
                DumpFormat::Lammps => LAMMPS_FILE,
                DumpFormat::Xyz => XYZ_FILE,
                DumpFormat::Vtk => PVD_FILE,
            });
            let Some((step, expected)) = continue_at else {
                cuts.push((f, path, None));
                continue;
            };
            let text = fs::read_to_string(&path).map_err(|e| refuse(&path, format!("({e})")))?;
            if f == DumpFormat::Vtk {
                let t_max = step as f64 * dt;
                vtk_frames = pvd_frames(&text)
                    .into_iter()
                    .filter(|(t, _)| *t <= t_max + 0.25 * dt)
                    .collect();
                if vtk_frames.len() != expected
                    || vtk_frames.iter().any(|(_, f)| !dir.join(f).is_file())
                {
                    return Err(refuse(
                        &path,
                        format!("does not list the {expected} .vtp frames written before the checkpoint"),
                    ));
                }
                cuts.push((f, path, None));
            } else {
                let (keep, frames) = frames_up_to(f, &text, step, dt);
                if frames != expected {
                    return Err(refuse(
                        &path,
                        format!(
                            "holds {frames} frames up to step {step}, not the {expected} written \
                             before the checkpoint"
                        ),
                    ));
                }
                cuts.push((f, path, Some(keep)));
            }
        }
        let mut d = Dumps {
            dir: dir.to_path_buf(),
            tray,
            formats: formats.clone(),
            streams: Vec::new(),
            vtk_frames,
        };
        for (f, path, keep) in cuts {
            match (f, keep) {
                (DumpFormat::Vtk, _) => {
                    create_dir(&dir.join(VTK_DIR))?;
                    if continue_at.is_none() {
                        // Frames of an earlier run in this folder must not pass for ours.
                        if let Ok(entries) = fs::read_dir(dir.join(VTK_DIR)) {
                            for e in entries.flatten() {
                                let name = e.file_name().to_string_lossy().into_owned();
                                if name.starts_with("frame_") && name.ends_with(".vtp") {
                                    fs::remove_file(e.path()).map_err(io(&e.path()))?;
                                }
                            }
                        }
                        write_atomic(&path, pvd_file(&[]).as_bytes())?;
                    }
                }
                (_, None) => {
                    let file = fs::File::create(&path).map_err(io(&path))?;
                    d.streams.push((f, file));
                }
                (_, Some(keep)) => {
                    let mut file = fs::OpenOptions::new()
                        .write(true)
                        .open(&path)
                        .map_err(io(&path))?;
                    file.set_len(keep as u64).map_err(io(&path))?;
                    file.seek(SeekFrom::End(0)).map_err(io(&path))?;
                    d.streams.push((f, file));
                }
            }
        }
        Ok(d)
    }

    /// Write one frame in every format.
    pub fn frame(&mut self, step: u64, t: f64, particles: &[Particle]) -> Result<(), Failure> {
        let tray = self.tray;
        for (f, file) in &mut self.streams {
            let text = match f {
                DumpFormat::Lammps => lammps_frame(&tray, step, particles),
                _ => xyz_frame(&tray, step, t, particles),
            };
            file.write_all(text.as_bytes())
                .map_err(|e| Failure::Io(format!("{} dump: {e}", f.name())))?;
        }
        if self.formats.contains(&DumpFormat::Vtk) {
            let name = vtp_name(self.vtk_frames.len());
            write_atomic(&self.dir.join(&name), vtp_file(particles).as_bytes())?;
            self.vtk_frames.push((t, name));
            write_atomic(
                &self.dir.join(PVD_FILE),
                pvd_file(&self.vtk_frames).as_bytes(),
            )?;
        }
        Ok(())
    }

    /// Everything written so far on the disk (at a checkpoint).
    pub fn sync(&mut self) -> Result<(), Failure> {
        for (f, file) in &mut self.streams {
            file.sync_data()
                .map_err(|e| Failure::Io(format!("{} dump: {e}", f.name())))?;
        }
        Ok(())
    }

    /// The files written, relative to the run folder.
    pub fn files(&self) -> Vec<String> {
        self.formats
            .iter()
            .map(|f| {
                match f {
                    DumpFormat::Lammps => LAMMPS_FILE,
                    DumpFormat::Xyz => XYZ_FILE,
                    DumpFormat::Vtk => PVD_FILE,
                }
                .to_string()
            })
            .collect()
    }
}

/// The length of the complete frames of a LAMMPS or XYZ dump text at steps up to `step`,
/// and their number.
fn frames_up_to(format: DumpFormat, text: &str, step: u64, dt: f64) -> (usize, usize) {
    let mut keep = 0;
    let mut frames = 0;
    let mut at = 0;
    while at < text.len() {
        let Some((frame_step, len)) = (match format {
            DumpFormat::Lammps => next_lammps_frame(&text[at..]),
            _ => next_xyz_frame(&text[at..], dt),
        }) else {
            break;
        };
        if frame_step > step {
            break;
        }
        at += len;
        keep = at;
        frames += 1;
    }
    (keep, frames)
}

/// Step and byte length of the complete LAMMPS frame that `text` starts with.
fn next_lammps_frame(text: &str) -> Option<(u64, usize)> {
    let mut lines = text.split_inclusive('\n');
    let mut len = 0;
    let mut line = |len: &mut usize| {
        lines.next().filter(|l| l.ends_with('\n')).inspect(|l| {
            *len += l.len();
        })
    };
    if line(&mut len)?.trim() != "ITEM: TIMESTEP" {
        return None;
    }
    let step = line(&mut len)?.trim().parse().ok()?;
    line(&mut len)?;
    let n: usize = line(&mut len)?.trim().parse().ok()?;
    for _ in 0..(4 + 1 + n) {
        line(&mut len)?;
    }
    Some((step, len))
}

/// Step (from `Step=`, else `Time=` / dt) and byte length of the complete XYZ frame that
/// `text` starts with.
fn next_xyz_frame(text: &str, dt: f64) -> Option<(u64, usize)> {
    let mut lines = text.split_inclusive('\n');
    let mut len = 0;
    let mut line = |len: &mut usize| {
        lines.next().filter(|l| l.ends_with('\n')).inspect(|l| {
            *len += l.len();
        })
    };
    let n: usize = line(&mut len)?.trim().parse().ok()?;
    let comment = line(&mut len)?;
    let value = |key: &str| {
        comment
            .split_whitespace()
            .find_map(|kv| kv.strip_prefix(key))
            .and_then(|v| v.parse::<f64>().ok())
    };
    let step = match value("Step=") {
        Some(s) => s as u64,
        None => (value("Time=")? / dt).round() as u64,
    };
    for _ in 0..n {
        line(&mut len)?;
    }
    Some((step, len))
}

/// (timestep, file) of each `DataSet` of a `.pvd` text.
pub fn pvd_frames(text: &str) -> Vec<(f64, String)> {
    let attr = |line: &str, key: &str| {
        let start = line.find(&format!("{key}=\""))? + key.len() + 2;
        let end = start + line[start..].find('"')?;
        Some(line[start..end].to_string())
    };
    text.lines()
        .filter(|l| l.trim_start().starts_with("<DataSet"))
        .filter_map(|l| Some((attr(l, "timestep")?.parse().ok()?, attr(l, "file")?)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn particles() -> Vec<Particle> {
        vec![
            Particle {
                species: Species::Large,
                diameter: 1.0,
                pos: [1.5, 0.1 + 0.2],
                vel: [-3.25, 1e-100],
            },
            Particle {
                species: Species::Small,
                diameter: 0.5,
                pos: [39.999_999_999_999_99, 0.0],
                vel: [0.0, 12.0],
            },
        ]
    }

    const TRAY: Tray = Tray {
        dimension: 2,
        w: 40.0,
        d_l: 1.0,
        d_s: 0.5,
    };

    #[test]
    fn numbers_read_back_to_the_same_bits() {
        for v in [
            0.1 + 0.2,
            1e-100,
            -3.25,
            39.999_999_999_999_99,
            1e20,
            5e-324,
            0.0,
        ] {
            assert_eq!(num(v).parse::<f64>().unwrap().to_bits(), v.to_bits(), "{v}");
        }
        assert_eq!(num(0.30000000000000004), "0.30000000000000004");
        assert_eq!(num(1e-100), "1e-100");
    }

    #[test]
    fn a_lammps_frame_is_dump_custom_text() {
        let f = lammps_frame(&TRAY, 5000, &particles());
        assert_eq!(
            f,
            "ITEM: TIMESTEP\n5000\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp pp\n0 40\n0 40\n\
             -0.5 0.5\nITEM: ATOMS id type x y z vx vy vz radius\n\
             1 1 1.5 0.30000000000000004 0 -3.25 1e-100 0 0.5\n\
             2 2 39.99999999999999 0 0 0 12 0 0.25\n"
        );
        assert_eq!(next_lammps_frame(&f), Some((5000, f.len())));
        assert_eq!(next_lammps_frame(&f[..f.len() - 1]), None);
    }

    #[test]
    fn an_xyz_frame_is_extended_xyz() {
        let f = xyz_frame(&TRAY, 5000, 0.5, &particles());
        let lines: Vec<&str> = f.lines().collect();
        assert_eq!(lines[0], "2");
        assert_eq!(
            lines[1],
            "Lattice=\"40 0 0 0 40 0 0 0 1\" Properties=species:S:1:pos:R:3:velo:R:3:radius:R:1:Z:I:1 \
             pbc=\"T T F\" Time=0.5 Step=5000"
        );
        assert_eq!(lines[2], "L 1.5 0.30000000000000004 0 -3.25 1e-100 0 0.5 0");
        assert_eq!(next_xyz_frame(&f, 1e-4), Some((5000, f.len())));
        let two = format!("{f}{}", xyz_frame(&TRAY, 6000, 0.6, &particles()));
        assert_eq!(
            frames_up_to(DumpFormat::Xyz, &two, 5999, 1e-4),
            (f.len(), 1)
        );
        assert_eq!(frames_up_to(DumpFormat::Xyz, &two, 6000, 1e-4).1, 2);
    }

    #[test]
    fn a_1d_frame_has_a_thin_box() {
        let tray = Tray {
            dimension: 1,
            w: 20.0,
            ..TRAY
        };
        let f = lammps_frame(&tray, 0, &particles());
        assert!(
            f.contains("ITEM: BOX BOUNDS pp ff ff\n0 20\n-0.5 0.5\n-0.5 0.5\n"),
            "{f}"
        );
        assert!(xyz_frame(&tray, 0, 0.0, &particles()).contains("pbc=\"T F F\""));
    }

    #[test]
    fn a_pvd_lists_its_frames() {
        let frames = vec![(0.0, vtp_name(0)), (0.5, vtp_name(1))];
        let text = pvd_file(&frames);
        assert!(text.contains(
            "<DataSet timestep=\"0.5\" group=\"\" part=\"0\" file=\"vtk/frame_00001.vtp\"/>"
        ));
        assert_eq!(pvd_frames(&text), frames);
        let vtp = vtp_file(&particles());
        assert!(vtp.contains("NumberOfPoints=\"2\" NumberOfVerts=\"2\""));
        assert!(vtp.contains(
            "<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n          1 2\n"
        ));
    }
}
