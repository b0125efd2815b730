//! The files of `shaketray run --dump` / `--movie` / `--from-lammps`, `export`, `plot
//! movie`, and the CLI conventions (`completions`, `man`, `--json`), on tiny systems. The
//! real readers (OVITO, ASE, LAMMPS) are tried by `tests/readers/run.sh`.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;
use common::{ok, shaketray, BIN};

fn scratch(name: &str) -> PathBuf {
    common::scratch("files", name)
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&fs::read_to_string(path).unwrap()).unwrap()
}

/// A LAMMPS dump custom text: (step, rows of (id, type, x, y, vx, vy, radius)).
type Frame = (u64, Vec<[f64; 7]>);

fn lammps_frames(path: &Path) -> Vec<Frame> {
    let text = fs::read_to_string(path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        assert_eq!(lines[i], "ITEM: TIMESTEP", "line {}", i + 1);
        let step = lines[i + 1].parse().unwrap();
        assert_eq!(lines[i + 2], "ITEM: NUMBER OF ATOMS");
        let n: usize = lines[i + 3].parse().unwrap();
        assert!(lines[i + 4].starts_with("ITEM: BOX BOUNDS "));
        assert_eq!(lines[i + 8], "ITEM: ATOMS id type x y z vx vy vz radius");
        let rows = lines[i + 9..i + 9 + n]
            .iter()
            .map(|l| {
                let f: Vec<f64> = l.split(' ').map(|x| x.parse().unwrap()).collect();
                assert_eq!(f.len(), 9, "{l}");
                assert_eq!((f[4], f[7]), (0.0, 0.0), "z and v_z");
                [f[0], f[1], f[2], f[3], f[5], f[6], f[8]]
            })
            .collect();
        out.push((step, rows));
        i += 9 + n;
    }
    out
}

/// (species, x, y, diameter, vx, vy) rows of a snapshot CSV.
fn snapshot_rows(path: &Path) -> Vec<[f64; 6]> {
    let text = fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("species,x_cm,y_cm,diameter_cm,vx_cm_s,vy_cm_s")
    );
    lines
        .map(|l| {
            let f: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            f.try_into().unwrap()
        })
        .collect()
}

const TINY: &[&str] = &["--w", "8", "--cells", "8", "--quiet"];

#[test]
fn dumps_hold_every_frame_in_each_format() {
    let dir = scratch("dumps");
    let out = dir.join("run");
    let o = out.to_str().unwrap();
    let mut args = vec![
        "run",
        "--t-end",
        "0.25",
        "--dump",
        "lammps,xyz",
        "--dump",
        "vtk",
        "--dump-every",
        "0.1",
        "--snapshots",
        "0.2",
        "--out",
        o,
    ];
    args.extend(TINY);
    ok(&args);
    let s = json(&out.join("summary.json"));
    let n =
        (s["counts"]["large"].as_u64().unwrap() + s["counts"]["small"].as_u64().unwrap()) as usize;
    assert_eq!(
        s["dumps"],
        serde_json::json!(["dump.lammpstrj", "particles.xyz", "particles.pvd"])
    );
    // Frames at 0, 0.1, 0.2 and the last step, 0.25 s.
    let frames = lammps_frames(&out.join("dump.lammpstrj"));
    let steps: Vec<u64> = frames.iter().map(|f| f.0).collect();
    assert_eq!(steps, [0, 1000, 2000, 2500]);
    let radius = |species: f64| if species == 0.0 { 0.5 } else { 0.25 };
    for (_, rows) in &frames {
        assert_eq!(rows.len(), n);
        for (k, r) in rows.iter().enumerate() {
            assert_eq!(r[0], (k + 1) as f64, "ids 1..N in order");
            assert_eq!(r[6], radius(r[1] - 1.0));
            assert!((0.0..8.0).contains(&r[2]) && (0.0..8.0).contains(&r[3]));
        }
    }
    // The frame at 0.2 s is the snapshot of 0.2 s (printed to 6 decimals there).
    let snap = snapshot_rows(&out.join("snapshots/t0000.2.csv"));
    for (a, b) in frames[2].1.iter().zip(&snap) {
        assert_eq!(a[1] - 1.0, b[0]);
        for (x, y) in [(a[2], b[1]), (a[3], b[2]), (a[4], b[4]), (a[5], b[5])] {
            assert!((x - y).abs() < 1e-6, "{x} vs {y}");
        }
        assert_eq!(2.0 * a[6], b[3]);
    }
    assert!(
        frames[3].1.iter().any(|r| r[4] != 0.0),
        "the particles move"
    );
    // XYZ: the same frames, the same numbers.
    let xyz = fs::read_to_string(out.join("particles.xyz")).unwrap();
    let lines: Vec<&str> = xyz.lines().collect();
    assert_eq!(lines.len(), 4 * (n + 2));
    for (k, (step, rows)) in frames.iter().enumerate() {
        let at = k * (n + 2);
        assert_eq!(lines[at], n.to_string());
        let comment = lines[at + 1];
        assert!(
            comment.starts_with(
                "Lattice=\"8 0 0 0 8 0 0 0 1\" \
                 Properties=species:S:1:pos:R:3:velo:R:3:radius:R:1:Z:I:1 pbc=\"T T F\" Time="
            ),
            "{comment}"
        );
        assert!(comment.ends_with(&format!(" Step={step}")), "{comment}");
        for (r, l) in rows.iter().zip(&lines[at + 2..at + 2 + n]) {
            let f: Vec<&str> = l.split(' ').collect();
            assert_eq!(f[0], if r[1] == 1.0 { "L" } else { "S" });
            let v: Vec<f64> = f[1..].iter().map(|x| x.parse().unwrap()).collect();
            assert_eq!(v, [r[2], r[3], 0.0, r[4], r[5], 0.0, r[6], 0.0]);
        }
    }
    // VTK: a .vtp per frame, listed with its time in the .pvd.
    let pvd = fs::read_to_string(out.join("particles.pvd")).unwrap();
    for (k, t) in ["0", "0.1", "0.2", "0.25"].iter().enumerate() {
        let file = format!("vtk/frame_{k:05}.vtp");
        assert!(
            pvd.contains(&format!(
                "timestep=\"{t}\" group=\"\" part=\"0\" file=\"{file}\""
            )),
            "{pvd}"
        );
        let vtp = fs::read_to_string(out.join(&file)).unwrap();
        assert!(vtp.contains(&format!("NumberOfPoints=\"{n}\"")));
        assert!(vtp.contains("Name=\"radius\"") && vtp.contains("Name=\"species\""));
        assert!(vtp.contains("Name=\"velocity\" NumberOfComponents=\"3\""));
    }
    assert!(!out.join("vtk/frame_00004.vtp").exists());
}

#[test]
fn a_state_goes_out_as_a_data_file_and_back_in() {
    let dir = scratch("exchange");
    let data = dir.join("state.data");
    let d = data.to_str().unwrap();
    // A fresh placement.
    let said = stdout(&ok(&[
        "export",
        "--lammps-data",
        d,
        "--w",
        "8",
        "--seed",
        "3",
    ]));
    assert!(
        said.contains("particles of the random placement of seed 3 at step 0"),
        "{said}"
    );
    let text = fs::read_to_string(&data).unwrap();
    assert!(text.starts_with("LAMMPS data file via shaketray"));
    assert!(text.contains("timestep = 0,"));
    assert!(text.contains("\n2 atom types\n\n0 8 xlo xhi\n0 8 ylo yhi\n-0.5 0.5 zlo zhi\n"));
    // Started from it, the run's first frame is that state, and the run is the run of that
    // placement but for round-off: the file holds each coordinate as the nearest double,
    // the kernel a 64-bit fixed-point number. The tolerances are the LAMMPS cross-check's
    // (tests/lammps_crosscheck.rs): 1e-12 for a loaded state, 2e-10 cm and 2e-8 cm/s after
    // 500 steps.
    let from = dir.join("from");
    let fresh = dir.join("fresh");
    let common = [
        "--t-end",
        "0.05",
        "--dump",
        "lammps",
        "--dump-every",
        "0.05",
        "--cells",
        "8",
        "--quiet",
    ];
    let mut a = vec!["run", "--from-lammps", d, "--out", from.to_str().unwrap()];
    a.extend(common);
    ok(&a);
    let mut b = vec![
        "run",
        "--w",
        "8",
        "--seed",
        "3",
        "--out",
        fresh.to_str().unwrap(),
    ];
    b.extend(common);
    ok(&b);
    let (fa, fb) = (
        json(&from.join("summary.json")),
        json(&fresh.join("summary.json")),
    );
    assert_eq!(fa["setup"]["w"], 8.0);
    assert_eq!(fa["counts"], fb["counts"]);
    assert_eq!(fa["initial_state"]["step"], 0);
    assert_eq!(fa["initial_state"]["source"], "data file");
    let frames = lammps_frames(&from.join("dump.lammpstrj"));
    let atoms: Vec<&str> = text
        .split("Atoms # sphere\n\n")
        .nth(1)
        .unwrap()
        .split("\n\n")
        .next()
        .unwrap()
        .lines()
        .collect();
    assert_eq!(atoms.len(), frames[0].1.len());
    for (l, r) in atoms.iter().zip(&frames[0].1) {
        let f: Vec<f64> = l.split(' ').map(|x| x.parse().unwrap()).collect();
        assert_eq!([f[0], f[1], f[2]], [r[0], r[1], 2.0 * r[6]]);
        assert!(
            (f[4] - r[2]).abs() <= 1e-12 && (f[5] - r[3]).abs() <= 1e-12,
            "{l}"
        );
    }
    let fresh_frames = lammps_frames(&fresh.join("dump.lammpstrj"));
    assert_eq!(fresh_frames[1].0, 500);
    let (mut dx, mut dv) = (0.0f64, 0.0f64);
    for (a, b) in frames[1].1.iter().zip(&fresh_frames[1].1) {
        for k in [2, 3] {
            let d = a[k] - b[k];
            dx = dx.max((d - 8.0 * (d / 8.0).round()).abs());
            dv = dv.max((a[k + 2] - b[k + 2]).abs());
        }
    }
    println!("from the data file vs the placement, after 500 steps: dx {dx:e} cm, dv {dv:e} cm/s");
    assert!(
        dx <= 2e-10 && dv <= 2e-8,
        "after 500 steps: dx {dx:e} cm, dv {dv:e} cm/s"
    );
    assert!(
        frames[1].1.iter().any(|r| r[4].abs() > 1.0),
        "the particles move"
    );
    // The last dump frame starts a run at its step: t = 0.05 s on to 0.1 s.
    let on = dir.join("on");
    let dump = from.join("dump.lammpstrj");
    let mut c = vec![
        "run",
        "--from-lammps",
        dump.to_str().unwrap(),
        "--t-end",
        "0.1",
        "--dump",
        "lammps",
        "--dump-every",
        "0.05",
        "--out",
        on.to_str().unwrap(),
    ];
    c.extend(&common[6..]);
    ok(&c);
    let s = json(&on.join("summary.json"));
    assert_eq!(s["initial_state"]["step"], 500);
    assert_eq!(s["initial_state"]["source"], "dump frame 2 (the last)");
    assert_eq!(s["results"]["steps"], 1000);
    assert_eq!(
        s["snapshots"][0]["t"], 0.05,
        "the default snapshots start at the start"
    );
    let on_frames = lammps_frames(&on.join("dump.lammpstrj"));
    assert_eq!(
        on_frames[0], frames[1],
        "the state read is the state written"
    );
    assert_eq!(
        on_frames.iter().map(|f| f.0).collect::<Vec<_>>(),
        [500, 1000]
    );

    // A checkpoint exports too: the state it holds, at its step.
    let stopped = dir.join("stopped");
    let mut child = Command::new(BIN)
        .args([
            "run", "--w", "8", "--cells", "8", "--t-end", "50", "--quiet",
        ])
        .args([
            "--checkpoint-every-steps",
            "500",
            "--out",
            stopped.to_str().unwrap(),
        ])
        .spawn()
        .unwrap();
    while !stopped.join("checkpoint.bin").exists() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "ended without a checkpoint"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let out = dir.join("ckpt.data");
    let said = stdout(&ok(&[
        "export",
        "--lammps-data",
        out.to_str().unwrap(),
        "--from",
        stopped.to_str().unwrap(),
    ]));
    assert!(said.contains("of the checkpoint in"), "{said}");
    let text = fs::read_to_string(&out).unwrap();
    let step: u64 = text
        .split("timestep = ")
        .nth(1)
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(step >= 500 && step.is_multiple_of(500), "step {step}");
    let velocities = text.split("Velocities\n\n").nth(1).unwrap();
    assert!(
        velocities.lines().any(|l| l.split(' ').nth(1) != Some("0")),
        "a moving state"
    );

    // Refusals name the file and the flag.
    let bad = |args: &[&str], code: i32, says: &str| {
        let o = shaketray(args);
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(code), "{args:?}: {e}");
        assert!(e.contains(says), "{args:?}: no '{says}' in {e}");
    };
    let x = dir.join("x").to_string_lossy().into_owned();
    bad(
        &["run", "--from-lammps", d, "--n-l", "3", "--out", &x],
        2,
        "drop --n-l",
    );
    bad(
        &["run", "--from-lammps", d, "--w", "9", "--out", &x],
        2,
        "box of side 8 cm, not --w 9",
    );
    bad(
        &["run", "--from-lammps", d, "--d-s", "0.6", "--out", &x],
        1,
        "(--d-s)",
    );
    bad(
        &["run", "--from-lammps", d, "--t-end", "0", "--out", &x],
        2,
        "not before --t-end",
    );
    bad(
        &["export", "--lammps-data", d, "--from", &x],
        2,
        "holds no checkpoint.bin",
    );
    bad(
        &["run", "--dump-every", "1", "--out", &x],
        2,
        "--dump-every needs --dump",
    );
    bad(
        &["run", "--dump", "pdb", "--out", &x],
        2,
        "invalid value 'pdb'",
    );
}

#[test]
fn a_1d_run_dumps_a_line_and_round_trips() {
    let dir = scratch("line");
    let out = dir.join("run");
    ok(&[
        "run",
        "--dim",
        "1",
        "--n-l",
        "4",
        "--n-s",
        "6",
        "--t-end",
        "0.2",
        "--tau",
        "0.1",
        "--dump",
        "lammps,xyz",
        "--dump-every",
        "0.1",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    let frames = lammps_frames(&out.join("dump.lammpstrj"));
    assert_eq!(frames.len(), 3);
    let text = fs::read_to_string(out.join("dump.lammpstrj")).unwrap();
    assert!(text.contains("ITEM: BOX BOUNDS pp ff ff\n0 20\n-0.5 0.5\n-0.5 0.5\n"));
    assert!(frames
        .iter()
        .all(|f| f.1.iter().all(|r| r[3] == 0.0 && r[5] == 0.0)));
    assert!(fs::read_to_string(out.join("particles.xyz"))
        .unwrap()
        .contains("pbc=\"T F F\""));
    // The block state exports, and a 1D run reads the line back.
    let data = dir.join("block.data");
    ok(&[
        "export",
        "--dim",
        "1",
        "--n-l",
        "4",
        "--n-s",
        "6",
        "--lammps-data",
        data.to_str().unwrap(),
    ]);
    let back = dir.join("back");
    ok(&[
        "run",
        "--dim",
        "1",
        "--from-lammps",
        data.to_str().unwrap(),
        "--t-end",
        "0.2",
        "--tau",
        "0.1",
        "--dump",
        "lammps",
        "--dump-every",
        "0.1",
        "--quiet",
        "--out",
        back.to_str().unwrap(),
    ]);
    // The block read back runs as the block (to round-off: see the 2D test).
    let back_frames = lammps_frames(&back.join("dump.lammpstrj"));
    for (a, b) in frames[2].1.iter().zip(&back_frames[2].1) {
        assert_eq!(a[1], b[1]);
        assert!(
            (a[2] - b[2]).abs() < 1e-10 && (a[4] - b[4]).abs() < 1e-8,
            "{a:?} {b:?}"
        );
    }
}

/// Frames of a GIF: (width, height, left, top) of each, and the first frame's pixels.
fn gif_frames(path: &Path) -> (u16, u16, usize, Vec<u8>) {
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::Indexed);
    let mut d = opts.read_info(fs::File::open(path).unwrap()).unwrap();
    let (w, h) = (d.width(), d.height());
    let mut count = 0;
    let mut first = Vec::new();
    while let Some(f) = d.read_next_frame().unwrap() {
        if count == 0 {
            assert_eq!((f.width, f.height), (w, h), "the first frame is whole");
            first = f.buffer.to_vec();
        }
        assert_eq!(f.delay, 10, "10 frames per second");
        count += 1;
    }
    (w, h, count, first)
}

#[test]
fn a_movie_has_a_frame_per_dump() {
    let dir = scratch("movie");
    let out = dir.join("run");
    let o = out.to_str().unwrap();
    let mut args = vec![
        "run",
        "--t-end",
        "0.4",
        "--movie",
        "--dump-every",
        "0.1",
        "--out",
        o,
    ];
    args.extend(TINY);
    ok(&args);
    let (w, h, frames, first) = gif_frames(&out.join("movie.gif"));
    assert_eq!((w, h, frames), (560, 640, 5));
    // The paper's style: white, the L particles grey (150), the S particles black.
    for level in [255u8, 150, 0] {
        let share = first.iter().filter(|&&p| p == level).count() as f64 / first.len() as f64;
        assert!(share > 0.01, "grey level {level}: {share}");
    }
    let s = json(&out.join("summary.json"));
    assert_eq!(
        s["dumps"],
        serde_json::json!(["dump.lammpstrj"]),
        "the movie's frames"
    );
    let has_ffmpeg = Command::new("ffmpeg").arg("-version").output().is_ok();
    if has_ffmpeg {
        assert_eq!(s["movie"], serde_json::json!(["movie.gif", "movie.mp4"]));
        let mp4 = fs::read(out.join("movie.mp4")).unwrap();
        assert_eq!(&mp4[4..8], b"ftyp");
    } else {
        println!("ffmpeg is not on the PATH here: movie.mp4 not checked");
        assert_eq!(s["movie"], serde_json::json!(["movie.gif"]));
    }
    // `plot movie` makes it again from the dump, byte for byte.
    let gif = fs::read(out.join("movie.gif")).unwrap();
    fs::remove_file(out.join("movie.gif")).unwrap();
    let said = stdout(&ok(&["plot", "movie", o]));
    assert!(said.contains("movie.gif"), "{said}");
    assert_eq!(fs::read(out.join("movie.gif")).unwrap(), gif);
    // A run without a dump has no movie to make.
    let plain = dir.join("plain");
    let mut args = vec!["run", "--t-end", "0.1", "--out", plain.to_str().unwrap()];
    args.extend(TINY);
    ok(&args);
    let e = shaketray(&["plot", "movie", plain.to_str().unwrap()]);
    assert_eq!(e.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&e.stderr).contains("dump.lammpstrj is missing"));
}

#[test]
fn json_goes_to_stdout_and_the_prose_to_stderr() {
    let dir = scratch("json");
    let out = dir.join("run");
    let mut args = vec![
        "run",
        "--t-end",
        "0.1",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(TINY);
    let o = ok(&args);
    let printed: serde_json::Value = serde_json::from_slice(&o.stdout).expect("stdout is JSON");
    assert_eq!(printed, json(&out.join("summary.json")));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("Phi_av = ") && e.contains("steps in"), "{e}");

    let sweep = dir.join("sweep");
    let o = ok(&[
        "sweep",
        "--w",
        "8",
        "--cells",
        "8",
        "--t-end",
        "0.1",
        "--vary",
        "rho_l=0.1,0.2",
        "--vary",
        "rho_s=0.1",
        "--quiet",
        "--json",
        "--out",
        sweep.to_str().unwrap(),
    ]);
    let table: serde_json::Value = serde_json::from_slice(&o.stdout).expect("stdout is JSON");
    assert!(String::from_utf8_lossy(&o.stderr).contains("ran 2 points"));
    assert_eq!(
        (table["ran"].as_u64(), table["total"].as_u64()),
        (Some(2), Some(2))
    );
    let points = table["points"].as_array().unwrap();
    let csv = fs::read_to_string(sweep.join("results.csv")).unwrap();
    assert_eq!(points.len(), csv.lines().count() - 1);
    assert_eq!(points[1]["rho_l"], 0.2);
    assert_eq!(points[1]["status"], "ok");
    assert!(points[1]["n_l"].is_u64() && points[1]["x_ave_l"].is_null());
    let hash = points[1]["state_hash"].as_str().unwrap();
    assert!(csv.lines().nth(2).unwrap().ends_with(hash));
}

#[test]
fn completions_and_manual_pages() {
    let bash = stdout(&ok(&["completions", "bash"]));
    assert!(bash.contains("_shaketray()") && bash.contains("complete -F _shaketray"));
    assert!(bash.contains("--from-lammps") && bash.contains("--dump-every"));
    for shell in ["zsh", "fish", "elvish", "powershell"] {
        assert!(
            stdout(&ok(&["completions", shell])).contains("shaketray"),
            "{shell}"
        );
    }
    assert_eq!(shaketray(&["completions", "tcsh"]).status.code(), Some(2));
    let man = stdout(&ok(&["man"]));
    assert!(
        man.starts_with(".ie \\n(.g .ds Aq") || man.contains(".TH shaketray"),
        "{man}"
    );
    assert!(man.contains(".TH shaketray 1"));
    assert!(man.contains("export"));
    let dir = scratch("man");
    let listed = stdout(&ok(&["man", "--out", dir.to_str().unwrap()]));
    for page in [
        "shaketray.1",
        "shaketray-run.1",
        "shaketray-export.1",
        "shaketray-plot-movie.1",
    ] {
        assert!(listed.contains(page), "{page} in {listed}");
        assert!(fs::read_to_string(dir.join(page)).unwrap().contains(".TH"));
    }
    assert!(fs::read_to_string(dir.join("shaketray-run.1"))
        .unwrap()
        .contains("from\\-lammps"));
}
