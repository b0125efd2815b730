//! LAMMPS state exchange: `shaketray export --lammps-data FILE` writes a data file, and
//! `shaketray run --from-lammps FILE` starts from a data file or the last frame of a dump.
//!
//! The data file is `atom_style sphere` (`Atoms # sphere`: id type diameter density x y z;
//! `Velocities`: id vx vy vz wx wy wz), cgs units, types 1 = L and 2 = S, the box [0, W) in
//! x and y and D_max thick in z around 0, as `tests/lammps/in.crosscheck` reads it. Its
//! first line says `timestep = N`, as LAMMPS's `write_data` does; LAMMPS ignores it, and
//! `--from-lammps` reads it back (the drive's phase depends on t = N dt). The density is
//! m / (4/3 pi r^3), LAMMPS's convention for spheres (also in 2D in the version tested,
//! 29 Sep 2021; later ones may use the area): an input should set the masses itself, as
//! in.crosscheck does with `set type 1 mass 1.0`.
//!
//! What `--from-lammps` reads: a data file (`Atoms` in the styles `sphere` or `atomic`,
//! from the section's `# style` hint or the number of columns; `Velocities` if present,
//! else the particles are at rest) or a `dump custom` text file, whose last complete frame
//! it takes (columns by name: id, type, x/xu/xs/xsu and y likewise, vx, vy, radius or
//! diameter, mass; others are ignored). Positions are taken relative to the box's low
//! corner and wrapped; the box must be square in x and y (2D) and not triclinic.

use std::path::Path;

use shaketray_kernel::Species;

use crate::dump::{num, Tray};
use crate::events::Particle;
use crate::failure::Failure;

/// Mass of each species, g, for the data file's density.
#[derive(Clone, Copy, Debug)]
pub struct Masses {
    pub m_l: f64,
    pub m_s: f64,
}

/// A LAMMPS data file of these particles at step `step`.
pub fn data_file(tray: &Tray, masses: Masses, step: u64, particles: &[Particle]) -> String {
    let h = num(tray.d_l.max(tray.d_s) / 2.0);
    let y_bounds = if tray.dimension == 1 {
        format!("-{h} {h}")
    } else {
        format!("0 {}", num(tray.w))
    };
    let mut s = format!(
        "LAMMPS data file via shaketray {} export, timestep = {step}, units = cgs\n\n\
         {} atoms\n2 atom types\n\n0 {} xlo xhi\n{y_bounds} ylo yhi\n-{h} {h} zlo zhi\n\n\
         Atoms # sphere\n\n",
        env!("CARGO_PKG_VERSION"),
        particles.len(),
        num(tray.w),
    );
    let volume = |d: f64| 4.0 / 3.0 * std::f64::consts::PI * (d / 2.0).powi(3);
    let (rho_l, rho_s) = (masses.m_l / volume(tray.d_l), masses.m_s / volume(tray.d_s));
    for (i, p) in particles.iter().enumerate() {
        let (t, rho) = match p.species {
            Species::Large => (1, rho_l),
            Species::Small => (2, rho_s),
        };
        let d = p.diameter;
        s.push_str(&format!(
            "{} {t} {} {} {} {} 0\n",
            i + 1,
            num(d),
            num(rho),
            num(p.pos[0]),
            num(p.pos[1])
        ));
    }
    s.push_str("\nVelocities\n\n");
    for (i, p) in particles.iter().enumerate() {
        s.push_str(&format!(
            "{} {} {} 0 0 0 0\n",
            i + 1,
            num(p.vel[0]),
            num(p.vel[1])
        ));
    }
    s
}

/// One atom as a LAMMPS file gives it.
#[derive(Clone, Debug, PartialEq)]
pub struct Atom {
    pub id: u64,
    pub kind: u32,
    pub pos: [f64; 3],
    pub vel: [f64; 3],
    pub radius: Option<f64>,
    pub mass: Option<f64>,
}

/// A state read from a LAMMPS file: the box (lo, hi per axis), the step and the atoms in
/// the order of their ids.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    pub what: String,
    pub bounds: [(f64, f64); 3],
    pub step: u64,
    pub atoms: Vec<Atom>,
}

fn bad(path: &Path, why: impl std::fmt::Display) -> Failure {
    Failure::Io(format!("{}: {why}", path.display()))
}

/// Read a data file or the last frame of a dump.
pub fn read(path: &Path) -> Result<State, Failure> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Failure::Io(format!("cannot read {}: {e}", path.display())))?;
    let mut state = if text.trim_start().starts_with("ITEM:") {
        read_dump(path, &text)?
    } else {
        read_data(path, &text)?
    };
    state.atoms.sort_by_key(|a| a.id);
    if let Some(w) = state.atoms.windows(2).find(|w| w[0].id == w[1].id) {
        return Err(bad(path, format!("atom id {} appears twice", w[0].id)));
    }
    if state.atoms.is_empty() {
        return Err(bad(path, "holds no atoms"));
    }
    Ok(state)
}

fn parse<T: std::str::FromStr>(path: &Path, line: usize, field: &str) -> Result<T, Failure> {
    field
        .parse()
        .map_err(|_| bad(path, format!("line {line}: '{field}' is not a number")))
}

fn read_data(path: &Path, text: &str) -> Result<State, Failure> {
    let mut lines = text.lines().enumerate();
    let first = lines.next().map(|(_, l)| l).unwrap_or_default();
    // `write_data` and `shaketray export` write "timestep = N" into the first line.
    let step = first
        .split("timestep =")
        .nth(1)
        .and_then(|r| r.split([',', ' ']).find(|s| !s.is_empty()))
        .map(|s| parse::<u64>(path, 1, s))
        .transpose()?
        .unwrap_or(0);
    let mut bounds = [None; 3];
    let mut n_atoms: Option<usize> = None;
    let mut section: Option<(String, String)> = None;
    let mut atoms: Vec<Atom> = Vec::new();
    let mut velocities: Vec<(u64, [f64; 3])> = Vec::new();
    for (i, raw) in lines {
        let line_no = i + 1;
        let (body, comment) = match raw.find('#') {
            Some(k) => (&raw[..k], raw[k + 1..].trim()),
            None => (raw, ""),
        };
        let body = body.trim();
        if body.is_empty() {
            continue;
        }
        let f: Vec<&str> = body.split_whitespace().collect();
        if f[0].starts_with(|c: char| c.is_ascii_alphabetic()) {
            section = Some((body.to_string(), comment.to_string()));
            continue;
        }
        match &section {
            None => {
                let key = f[1..].join(" ");
                let bound = f.get(2..).map(|k| k.join(" ")).unwrap_or_default();
                if let "xlo xhi" | "ylo yhi" | "zlo zhi" = bound.as_str() {
                    let axis = usize::from(bound.as_bytes()[0] - b'x');
                    bounds[axis] = Some((parse(path, line_no, f[0])?, parse(path, line_no, f[1])?));
                    continue;
                }
                match key.as_str() {
                    "atoms" => n_atoms = Some(parse(path, line_no, f[0])?),
                    _ if body.ends_with("xy xz yz") => {
                        return Err(bad(path, "a triclinic box (xy xz yz) is not a tray"));
                    }
                    _ => {}
                }
            }
            Some((name, style)) if name == "Atoms" => {
                let nums: Vec<f64> = f
                    .iter()
                    .map(|s| parse(path, line_no, s))
                    .collect::<Result<_, _>>()?;
                // sphere: id type diameter density x y z [ix iy iz]; atomic: id type x y z [...]
                let sphere = match style.as_str() {
                    "sphere" => true,
                    "atomic" => false,
                    "" => match nums.len() {
                        7 | 10 => true,
                        5 | 8 => false,
                        n => {
                            return Err(bad(
                                path,
                                format!(
                                    "line {line_no}: {n} columns in Atoms; give the atom style \
                                     as 'Atoms # sphere' or 'Atoms # atomic'"
                                ),
                            ))
                        }
                    },
                    other => {
                        return Err(bad(
                            path,
                            format!(
                                "Atoms # {other}: only the atom styles sphere and atomic are read"
                            ),
                        ))
                    }
                };
                let need = if sphere { 7 } else { 5 };
                if nums.len() < need {
                    return Err(bad(
                        path,
                        format!("line {line_no}: {} columns, {need} needed", nums.len()),
                    ));
                }
                let at = if sphere { 4 } else { 2 };
                let image = |k: usize| nums.get(at + 3 + k).copied().unwrap_or(0.0);
                let mut pos = [nums[at], nums[at + 1], nums[at + 2]];
                for (k, p) in pos.iter_mut().enumerate() {
                    if let Some((lo, hi)) = bounds[k] {
                        *p += image(k) * (hi - lo);
                    }
                }
                atoms.push(Atom {
                    id: nums[0] as u64,
                    kind: nums[1] as u32,
                    pos,
                    vel: [0.0; 3],
                    radius: sphere.then(|| nums[2] / 2.0),
                    mass: None,
                });
            }
            Some((name, _)) if name == "Velocities" => {
                if f.len() < 4 {
                    return Err(bad(
                        path,
                        format!("line {line_no}: a velocity needs id vx vy vz"),
                    ));
                }
                velocities.push((
                    parse(path, line_no, f[0])?,
                    [
                        parse(path, line_no, f[1])?,
                        parse(path, line_no, f[2])?,
                        parse(path, line_no, f[3])?,
                    ],
                ));
            }
            Some(_) => {} // Masses, Pair Coeffs, ...: not the state
        }
    }
    let bounds = [0, 1, 2].map(|k| bounds[k]);
    let [Some(x), Some(y), Some(z)] = bounds else {
        return Err(bad(
            path,
            "the header must give xlo xhi, ylo yhi and zlo zhi",
        ));
    };
    if n_atoms != Some(atoms.len()) {
        return Err(bad(
            path,
            format!(
                "the header says {} atoms, the Atoms section holds {}",
                n_atoms.map_or("no number of".into(), |n| n.to_string()),
                atoms.len()
            ),
        ));
    }
    atoms.sort_by_key(|a| a.id);
    for (id, v) in velocities {
        match atoms.binary_search_by_key(&id, |a| a.id) {
            Ok(k) => atoms[k].vel = v,
            Err(_) => return Err(bad(path, format!("Velocities: no atom with id {id}"))),
        }
    }
    Ok(State {
        what: "data file".into(),
        bounds: [x, y, z],
        step,
        atoms,
    })
}

/// The last complete frame of a dump custom (or dump atom-like) text.
fn read_dump(path: &Path, text: &str) -> Result<State, Failure> {
    let mut frames = dump_frames(path, text)?;
    let n = frames.len();
    let mut state = frames
        .pop()
        .ok_or_else(|| bad(path, "holds no complete dump frame"))?;
    state.what = format!("dump frame {n} (the last)");
    Ok(state)
}

/// Every complete frame of a dump file, atoms in the order of their ids.
pub fn read_dump_frames(path: &Path) -> Result<Vec<State>, Failure> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Failure::Io(format!("cannot read {}: {e}", path.display())))?;
    let mut frames = dump_frames(path, &text)?;
    for f in &mut frames {
        f.atoms.sort_by_key(|a| a.id);
    }
    Ok(frames)
}

fn dump_frames(path: &Path, text: &str) -> Result<Vec<State>, Failure> {
    // A last line without its newline may be a number cut short.
    let text = &text[..text.rfind('\n').map_or(0, |k| k + 1)];
    let lines: Vec<&str> = text.lines().collect();
    let mut frames = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        if lines[i].trim() != "ITEM: TIMESTEP" {
            i += 1;
            continue;
        }
        let Some(frame) = dump_frame(path, &lines, i)? else {
            break; // cut short: the frames before it stand
        };
        frames.push(frame.0);
        i = frame.1;
    }
    Ok(frames)
}

/// The frame starting at line `i`, and the line after it; None when cut short.
fn dump_frame(path: &Path, lines: &[&str], i: usize) -> Result<Option<(State, usize)>, Failure> {
    let get = |k: usize| lines.get(i + k).map(|l| l.trim());
    let (Some(step), Some(_), Some(n), Some(box_line)) = (get(1), get(2), get(3), get(4)) else {
        return Ok(None);
    };
    let step: u64 = parse(path, i + 2, step)?;
    let n: usize = parse(path, i + 4, n)?;
    if !box_line.starts_with("ITEM: BOX BOUNDS") {
        return Err(bad(
            path,
            format!("line {}: ITEM: BOX BOUNDS expected", i + 5),
        ));
    }
    if box_line.contains("xy") {
        return Err(bad(path, "a triclinic box (xy xz yz) is not a tray"));
    }
    let mut bounds = [(0.0, 0.0); 3];
    for (k, b) in bounds.iter_mut().enumerate() {
        let Some(l) = get(5 + k) else { return Ok(None) };
        let f: Vec<&str> = l.split_whitespace().collect();
        if f.len() < 2 {
            return Err(bad(path, format!("line {}: lo hi expected", i + 6 + k)));
        }
        *b = (parse(path, i + 6 + k, f[0])?, parse(path, i + 6 + k, f[1])?);
    }
    let Some(header) = get(8) else {
        return Ok(None);
    };
    let Some(cols) = header.strip_prefix("ITEM: ATOMS") else {
        return Err(bad(path, format!("line {}: ITEM: ATOMS expected", i + 9)));
    };
    let cols: Vec<&str> = cols.split_whitespace().collect();
    let col = |names: &[&'static str]| -> Option<(usize, &'static str)> {
        names
            .iter()
            .find_map(|n| cols.iter().position(|c| c == n).map(|k| (k, *n)))
    };
    let need = |names: &[&'static str]| {
        col(names).ok_or_else(|| {
            bad(
                path,
                format!(
                    "the dump has no column {} (it has: {})",
                    names.join(" or "),
                    cols.join(" ")
                ),
            )
        })
    };
    let id = need(&["id"])?.0;
    let kind = need(&["type"])?.0;
    let axes = [
        need(&["x", "xu", "xs", "xsu"])?,
        need(&["y", "yu", "ys", "ysu"])?,
    ];
    let z = col(&["z", "zu", "zs", "zsu"]);
    let vel = [col(&["vx"]), col(&["vy"]), col(&["vz"])];
    let radius = col(&["radius"]).map(|c| (c.0, 1.0));
    let radius = radius.or(col(&["diameter"]).map(|c| (c.0, 0.5)));
    let mass = col(&["mass"]);
    let mut atoms = Vec::with_capacity(n);
    for k in 0..n {
        let Some(l) = get(9 + k) else { return Ok(None) };
        let line_no = i + 10 + k;
        let f: Vec<&str> = l.split_whitespace().collect();
        if f.len() < cols.len() {
            return Ok(None); // the last line of a dump being written
        }
        let v = |c: usize| parse::<f64>(path, line_no, f[c]);
        let coordinate = |(c, name): (usize, &str), axis: usize| -> Result<f64, Failure> {
            let x = v(c)?;
            let (lo, hi) = bounds[axis];
            Ok(if name.contains('s') {
                lo + x * (hi - lo)
            } else {
                x
            })
        };
        let mut pos = [coordinate(axes[0], 0)?, coordinate(axes[1], 1)?, 0.0];
        if let Some(c) = z {
            pos[2] = coordinate(c, 2)?;
        }
        let mut velocity = [0.0; 3];
        for (a, c) in vel.iter().enumerate() {
            if let Some((c, _)) = c {
                velocity[a] = v(*c)?;
            }
        }
        atoms.push(Atom {
            id: parse(path, line_no, f[id])?,
            kind: parse(path, line_no, f[kind])?,
            pos,
            vel: velocity,
            radius: radius
                .map(|(c, scale)| v(c).map(|r| r * scale))
                .transpose()?,
            mass: mass.map(|(c, _)| v(c)).transpose()?,
        });
    }
    Ok(Some((
        State {
            what: String::new(),
            bounds,
            step,
            atoms,
        },
        i + 9 + n,
    )))
}

/// Relative difference, for comparing a file's diameters and masses with the setup's.
fn differs(a: f64, b: f64) -> bool {
    (a - b).abs() > 1e-12 * a.abs().max(b.abs())
}

/// The particles of a LAMMPS state for a tray of `dimension` with the setup's diameters
/// and masses: species from the types (1 = L, 2 = S), positions relative to the box's low
/// corner. Returns the box side (x) and the particles.
pub fn particles(
    path: &Path,
    state: &State,
    dimension: u8,
    d: [f64; 2],
    m: [f64; 2],
) -> Result<(f64, Vec<Particle>), Failure> {
    let [(xlo, xhi), (ylo, yhi), _] = state.bounds;
    let w = xhi - xlo;
    if !(w.is_finite() && w > 0.0) {
        return Err(bad(path, format!("the box is {xlo} .. {xhi} in x")));
    }
    if dimension == 2 && differs(yhi - ylo, w) {
        return Err(bad(
            path,
            format!(
                "the box is {w} x {} cm; the tray is a square (W x W) torus",
                yhi - ylo
            ),
        ));
    }
    let mut out = Vec::with_capacity(state.atoms.len());
    for a in &state.atoms {
        let species = match a.kind {
            1 => Species::Large,
            2 => Species::Small,
            t => {
                return Err(bad(
                    path,
                    format!("atom {} has type {t}; types are 1 (L) and 2 (S)", a.id),
                ))
            }
        };
        let s = species.index();
        let name = ["l", "s"][s];
        if let Some(r) = a.radius {
            if differs(2.0 * r, d[s]) {
                return Err(bad(
                    path,
                    format!(
                        "atom {} (type {}) has diameter {} cm, the run's is {} (--d-{name})",
                        a.id,
                        a.kind,
                        2.0 * r,
                        d[s]
                    ),
                ));
            }
        }
        if let Some(mass) = a.mass {
            if differs(mass, m[s]) {
                return Err(bad(
                    path,
                    format!(
                        "atom {} (type {}) has mass {mass} g, the run's is {} (--m-{name})",
                        a.id, a.kind, m[s]
                    ),
                ));
            }
        }
        let (x, y) = (
            a.pos[0] - xlo,
            a.pos[1] - if dimension == 2 { ylo } else { 0.0 },
        );
        if dimension == 1 && (y != 0.0 || a.vel[1] != 0.0) {
            return Err(bad(
                path,
                format!(
                    "atom {} is at y = {y} with v_y = {}; a 1D run needs y = 0 and v_y = 0",
                    a.id, a.vel[1]
                ),
            ));
        }
        let wrap = |v: f64, w: f64| {
            let r = v.rem_euclid(w);
            if r >= w {
                0.0
            } else {
                r
            }
        };
        out.push(Particle {
            species,
            diameter: d[s],
            pos: [wrap(x, w), if dimension == 2 { wrap(y, w) } else { 0.0 }],
            vel: [a.vel[0], if dimension == 2 { a.vel[1] } else { 0.0 }],
        });
    }
    Ok((w, out))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dump::lammps_frame;

    const TRAY: Tray = Tray {
        dimension: 2,
        w: 10.0,
        d_l: 1.0,
        d_s: 0.5,
    };

    fn sample() -> Vec<Particle> {
        vec![
            Particle {
                species: Species::Small,
                diameter: 0.5,
                pos: [0.1 + 0.2, 9.75],
                vel: [1e-100, -2.5],
            },
            Particle {
                species: Species::Large,
                diameter: 1.0,
                pos: [5.0, 0.0],
                vel: [3.0, 0.0],
            },
        ]
    }

    fn back(text: &str) -> Result<(f64, Vec<Particle>, u64), Failure> {
        let dir = std::env::temp_dir().join(format!("shaketray-lammps-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(format!("state-{}", text.len()));
        std::fs::write(&path, text).unwrap();
        let state = read(&path)?;
        let (w, p) = particles(&path, &state, 2, [1.0, 0.5], [1.0, 0.025])?;
        Ok((w, p, state.step))
    }

    #[test]
    fn a_data_file_reads_back_bit_for_bit() {
        let text = data_file(
            &TRAY,
            Masses {
                m_l: 1.0,
                m_s: 0.025,
            },
            1234,
            &sample(),
        );
        assert!(text.starts_with("LAMMPS data file via shaketray"));
        assert!(text
            .contains("\n2 atoms\n2 atom types\n\n0 10 xlo xhi\n0 10 ylo yhi\n-0.5 0.5 zlo zhi\n"));
        assert_eq!(back(&text).unwrap(), (10.0, sample(), 1234));
    }

    #[test]
    fn the_last_dump_frame_is_read_and_a_cut_one_ignored() {
        let mut text = lammps_frame(&TRAY, 100, &sample());
        let mut later = sample();
        later[0].pos[0] = 0.5;
        text.push_str(&lammps_frame(&TRAY, 200, &later));
        let third = lammps_frame(&TRAY, 300, &sample());
        text.push_str(&third[..third.len() - 10]);
        assert_eq!(back(&text).unwrap(), (10.0, later, 200));
    }

    #[test]
    fn a_lammps_write_data_file_is_read() {
        // As LAMMPS 29 Sep 2021 writes it (image flags, the sphere's angular velocity).
        let text = "LAMMPS data file via write_data, version 29 Sep 2021, timestep = 500\n\n\
                    2 atoms\n2 atom types\n\n-5 5 xlo xhi\n-5 5 ylo yhi\n-0.5 0.5 zlo zhi\n\n\
                    Atoms # sphere\n\n1 1 1 1.9098593171027443 -4.5 4 0 1 0 0\n\
                    2 2 0.5 1 4 -5 0 0 0 0\n\nVelocities\n\n2 0 1 0 0 0 0\n1 1.5 0 0 0 0 0\n";
        let (w, p, step) = back(text).unwrap();
        assert_eq!((w, step), (10.0, 500));
        // x = -4.5 + 10 (image flag 1) = 5.5 -> 10.5 from xlo -> wrapped 0.5.
        assert_eq!(p[0].pos, [0.5, 9.0]);
        assert_eq!(p[0].vel, [1.5, 0.0]);
        assert_eq!(
            (p[1].species, p[1].pos, p[1].vel),
            (Species::Small, [9.0, 0.0], [0.0, 1.0])
        );
    }

    #[test]
    fn a_state_of_another_tray_is_refused_with_the_flag_to_change() {
        let text = data_file(
            &TRAY,
            Masses {
                m_l: 1.0,
                m_s: 0.025,
            },
            0,
            &sample(),
        );
        let e = back(&text.replace("2 0.5 ", "2 0.6 "))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("diameter 0.6 cm, the run's is 0.5 (--d-s)"),
            "{e}"
        );
        let e = back(&text.replace("\n1 2 ", "\n1 3 "))
            .unwrap_err()
            .to_string();
        assert!(e.contains("atom 1 has type 3"), "{e}");
        let e = back(&text.replace("0 10 ylo", "0 12 ylo"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("10 x 12 cm"), "{e}");
        let e = back(&text.replace("2 atoms", "3 atoms"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("says 3 atoms, the Atoms section holds 2"), "{e}");
    }
}
