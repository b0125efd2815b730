//! Checkpoints of `shaketray run`: a run killed (SIGKILL) at random moments and continued
//! with `--resume` ends exactly as the run that was never interrupted, and a damaged or
//! foreign checkpoint is refused without changing anything.
//!
//! The kill delays are random; each test prints its seed, and `SHAKETRAY_KILL_SEED=<seed>`
//! repeats a failure's delays.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use serde_json::Value;

mod common;
use common::{everything, ok, shaketray, BIN};

fn scratch(name: &str) -> PathBuf {
    common::scratch("ckpt", name)
}

fn args_with(base: &[&str], out: &Path, extra: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = base.iter().map(|s| s.to_string()).collect();
    a.extend(extra.iter().map(|s| s.to_string()));
    a.push("--out".into());
    a.push(out.to_string_lossy().into_owned());
    a
}

/// Relative path -> bytes of every finished file under `dir` (temporary files, whose names
/// start with '.', excluded).
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    common::finished_files(dir)
}

/// summary.json without what may differ between an interrupted and an uninterrupted run:
/// the timings. (The neighbour-list work counters agree too: a checkpoint holds where the
/// list was built, and a resume builds it there.)
fn summary_without_timing(dir: &Path) -> Value {
    let mut s: Value =
        serde_json::from_slice(&fs::read(dir.join("summary.json")).unwrap()).unwrap();
    let o = s.as_object_mut().unwrap();
    assert!(o.remove("performance").is_some());
    assert!(o.remove("timing").is_some());
    s
}

/// `other` holds the files of `whole`, byte for byte, and the same summary but for
/// timings; `context` goes into every failure.
fn assert_same_outputs(whole: &Path, other: &Path, context: &str) {
    let (a, b) = (files(whole), files(other));
    assert_eq!(
        a.keys().collect::<Vec<_>>(),
        b.keys().collect::<Vec<_>>(),
        "{context}"
    );
    for (name, bytes) in &a {
        if name != "summary.json" {
            assert!(bytes == &b[name], "{name} differs; {context}");
        }
    }
    assert_eq!(
        summary_without_timing(other),
        summary_without_timing(whole),
        "{context}"
    );
}

/// A small 2D run: 25,000 steps, Phi every 500, Phi_av over every sample (T is shorter
/// than the default 10 s), snapshots at 0, 0.6, 1.2 and T.
const SMALL_2D: [&str; 9] = [
    "run",
    "--w",
    "8",
    "--cells",
    "8",
    "--t-end",
    "2.5",
    "--snapshots",
    "0,0.6,1.2,2.5",
];

/// A seed for the kill delays: from the environment to repeat a run, else the clock.
fn kill_seed() -> u64 {
    std::env::var("SHAKETRAY_KILL_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| {
            SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .unwrap()
                .as_nanos() as u64
        })
}

/// SplitMix64: uniform fractions in [0, 1).
struct Rng(u64);

impl Rng {
    fn fraction(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        (z ^ (z >> 31)) as f64 / 2f64.powi(64)
    }
}

/// Start `args` with stdout dropped and stderr into `log`.
fn spawn_logged(args: &[String], log: &Path) -> std::process::Child {
    Command::new(BIN)
        .args(args)
        .stdout(Stdio::null())
        .stderr(fs::File::create(log).unwrap())
        .spawn()
        .unwrap()
}

/// Start `args` with stderr into `log`; once `ready()` holds, wait `delay` more and SIGKILL
/// it, unless it ends first. Whether it was killed, and its stderr.
fn kill_after(
    args: &[String],
    log: &Path,
    ready: impl Fn() -> bool,
    delay: Duration,
) -> (bool, String) {
    let mut child = spawn_logged(args, log);
    let start = Instant::now();
    let mut since: Option<Instant> = None;
    let killed = loop {
        if child.try_wait().unwrap().is_some() {
            break false;
        }
        assert!(start.elapsed() < Duration::from_secs(120), "hangs");
        if since.is_none() && ready() {
            since = Some(Instant::now());
        }
        if since.is_some_and(|t| t.elapsed() >= delay) {
            child.kill().unwrap(); // SIGKILL on Unix
            child.wait().unwrap();
            break true;
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    (killed, fs::read_to_string(log).unwrap())
}

/// The step a resume says it continues from.
fn resumed_step(stderr: &str) -> Option<u64> {
    stderr
        .split("resuming from the checkpoint at t = ")
        .nth(1)?
        .split("(step ")
        .nth(1)?
        .split(' ')
        .next()?
        .parse()
        .ok()
}

/// Run `base` uninterrupted into `whole`; then into `killed` with frequent checkpoints,
/// killed at a random moment after its first checkpoint, resumed and killed again at a
/// random moment, and resumed to the end. Both folders must hold the same files, byte for
/// byte, and the same summary but for timings.
fn killed_and_resumed_equals_whole(name: &str, base: &[&str], checkpoint_steps: &str) {
    let dir = scratch(name);
    let whole = dir.join("whole");
    let t = Instant::now();
    ok(&args_with(base, &whole, &["--quiet"]));
    let t_whole = t.elapsed();

    let seed = kill_seed();
    let mut rng = Rng(seed);
    let killed = dir.join("killed");
    let ckpt = killed.join("checkpoint.bin");
    let args = args_with(
        base,
        &killed,
        &["--checkpoint-every-steps", checkpoint_steps],
    );
    let mut resume = args.clone();
    resume.push("--resume".into());
    let log = dir.join("stderr.txt");

    // First kill: a random moment after the first checkpoint; should the run end before
    // it (a machine faster than when `whole` ran), again from scratch with less time.
    let mut most = t_whole.mul_f64(0.4);
    loop {
        let delay = most.mul_f64(rng.fraction());
        println!("{name}: uninterrupted {t_whole:?}; first kill {delay:?} after the first checkpoint (SHAKETRAY_KILL_SEED={seed})");
        if kill_after(&args, &log, || ckpt.exists(), delay).0 {
            break;
        }
        most /= 2;
        assert!(
            most > Duration::from_millis(10),
            "never killed; seed {seed}"
        );
        fs::remove_dir_all(&killed).unwrap();
    }
    // Second kill: a random moment into the first resume.
    let delay = t_whole.mul_f64(0.1 + 0.3 * rng.fraction());
    println!("{name}: second kill {delay:?} into the resume");
    let (second_killed, stderr) = kill_after(&resume, &log, || true, delay);
    let step = resumed_step(&stderr).unwrap_or_else(|| panic!("not resumed:\n{stderr}"));
    assert!(step > 0, "resumed from step 0; seed {seed}");
    // To the end.
    let last = ok(&resume);
    let stderr = String::from_utf8_lossy(&last.stderr);
    if second_killed {
        assert!(resumed_step(&stderr).is_some(), "not resumed:\n{stderr}");
    } else {
        assert!(stderr.contains("nothing to do"), "{stderr}");
    }

    assert!(!ckpt.exists(), "a finished run keeps no checkpoint");
    assert!(
        !fs::read_dir(&killed)
            .unwrap()
            .flatten()
            .any(|e| e.file_name().to_string_lossy().starts_with(".checkpoint")),
        "temporary checkpoints are cleaned up"
    );
    assert_same_outputs(&whole, &killed, &format!("seed {seed}"));
}

#[test]
fn a_killed_2d_run_resumes_to_the_uninterrupted_result() {
    // A checkpoint at every sample (every 500 steps).
    killed_and_resumed_equals_whole("2d", &SMALL_2D, "500");
}

#[test]
fn a_killed_1d_run_resumes_to_the_uninterrupted_result() {
    // 200,000 steps, the meter's window [5, 20] s sampled at every step.
    killed_and_resumed_equals_whole(
        "1d",
        &[
            "run", "--dim", "1", "--n-l", "5", "--n-s", "8", "--t-end", "20", "--tau", "5",
        ],
        "5000",
    );
}

#[test]
fn a_killed_run_with_dumps_resumes_to_the_uninterrupted_dumps() {
    // The dump files are cut back to the checkpoint's frames and continued: byte for byte
    // those of the run never interrupted (the .vtp frames and the .pvd too). A frame every
    // 500 steps, a checkpoint every 1500: a kill finds frames past the last checkpoint.
    let mut base = SMALL_2D.to_vec();
    base.extend(["--dump", "lammps,xyz,vtk", "--dump-every", "0.05"]);
    killed_and_resumed_equals_whole("dumps", &base, "1500");
}

/// Start `args`, and kill it as soon as it has written a checkpoint.
fn kill_after_first_checkpoint(args: &[String], dir: &Path) {
    let mut child = Command::new(BIN)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !dir.join("checkpoint.bin").exists() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "ended without a checkpoint"
        );
        assert!(start.elapsed() < Duration::from_secs(60), "no checkpoint");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
}

fn refused(args: &[String], code: i32, says: &[&str]) {
    let out = shaketray(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "{args:?}:\n{stderr}");
    for s in says {
        assert!(stderr.contains(s), "{args:?}: no '{s}' in:\n{stderr}");
    }
}

#[test]
fn damaged_or_foreign_checkpoints_are_refused_and_nothing_changes() {
    let dir = scratch("refuse");
    let out = dir.join("run");
    let base = [
        "run", "--w", "8", "--cells", "8", "--t-end", "50", "--quiet",
    ];
    let args = args_with(&base, &out, &["--checkpoint-every-steps", "500"]);
    kill_after_first_checkpoint(&args, &out);
    let mut resume = args.clone();
    resume.push("--resume".into());
    let ckpt = out.join("checkpoint.bin");
    let good = fs::read(&ckpt).unwrap();

    // A flipped bit anywhere, or a cut, is refused by the checksum; nothing is touched.
    for at in [0, 20, good.len() / 2, good.len() - 1] {
        let mut bad = good.clone();
        bad[at] ^= 0x04;
        fs::write(&ckpt, &bad).unwrap();
        let before = everything(&out);
        refused(
            &resume,
            1,
            &["cannot resume", "checkpoint.bin", "nothing was changed"],
        );
        assert_eq!(everything(&out), before, "flip at {at}");
    }
    fs::write(&ckpt, &good[..good.len() - 100]).unwrap();
    let before = everything(&out);
    refused(&resume, 1, &["checksum mismatch", "nothing was changed"]);
    assert_eq!(everything(&out), before);

    fs::write(&ckpt, &good).unwrap();
    let before = everything(&out);
    // Other arguments: named, refused.
    let mut other = args_with(
        &base,
        &out,
        &["--checkpoint-every-steps", "500", "--seed", "2", "--resume"],
    );
    refused(&other, 2, &["other arguments", "--seed 1 (now 2)"]);
    other = args_with(
        &[
            "run", "--w", "8", "--cells", "8", "--t-end", "50", "--format", "svg",
        ],
        &out,
        &["--resume"],
    );
    refused(&other, 2, &["--format png (now svg)"]);
    // A series CSV that no longer matches the checkpoint.
    let phi = out.join("phi.csv");
    let csv = fs::read(&phi).unwrap();
    fs::write(&phi, &csv[..csv.len() / 2]).unwrap();
    refused(&resume, 1, &["phi.csv", "fewer than"]);
    fs::write(&phi, &csv).unwrap();
    // A new run into the folder of an unfinished one.
    refused(&args, 2, &["unfinished run", "--resume"]);
    assert_eq!(everything(&out), before);
}

/// Send the signal `name` (as `kill -s` spells it) to a running child.
fn send(child: &std::process::Child, name: &str) {
    let status = Command::new("kill")
        .args(["-s", name, &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(status.success(), "kill -s {name}");
}

/// Start `args` with stderr into `log`, wait until the log shows `lines` progress lines
/// (the run is under way), send the signal `name`, and return the exit code and the log.
fn signal_when(args: &[String], log: &Path, lines: usize, name: &str) -> (Option<i32>, String) {
    let mut child = spawn_logged(args, log);
    let start = Instant::now();
    while fs::read_to_string(log).unwrap().matches(" elapsed").count() < lines {
        assert!(
            child.try_wait().unwrap().is_none(),
            "ended before {lines} progress lines:\n{}",
            fs::read_to_string(log).unwrap()
        );
        assert!(start.elapsed() < Duration::from_secs(120), "no progress");
        std::thread::sleep(Duration::from_millis(2));
    }
    send(&child, name);
    let status = child.wait().unwrap();
    (status.code(), fs::read_to_string(log).unwrap())
}

#[test]
fn a_signalled_run_saves_a_checkpoint_stops_and_resumes_to_the_uninterrupted_result() {
    // Periodic checkpoints off: SIGTERM (what a batch scheduler sends at a job's time
    // limit) stops the run at its next sample with a checkpoint and exit 143; SIGINT
    // (Ctrl-C) stops the resumed run the same way with 130; a last --resume ends with the
    // files of the run that was never stopped, byte for byte.
    let base = SMALL_2D;
    let dir = scratch("signal");
    let whole = dir.join("whole");
    ok(&args_with(&base, &whole, &["--quiet"]));
    let stopped = dir.join("stopped");
    let args = args_with(&base, &stopped, &["--checkpoint-every", "0"]);
    let mut resume = args.clone();
    resume.push("--resume".into());
    let log = dir.join("stderr.txt");
    let mut last_step = 0;
    for (a, name, code) in [(&args, "TERM", 143), (&resume, "INT", 130)] {
        // The progress lines (stderr is not a terminal) come at every tenth of the way: the
        // third is about 20% in.
        let (got, stderr) = signal_when(a, &log, 3, name);
        assert_eq!(got, Some(code), "SIG{name}:\n{stderr}");
        let said = format!("stopped: SIG{name} at t = ");
        assert!(stderr.contains(&said), "no '{said}' in:\n{stderr}");
        assert!(stderr.contains("--resume"), "{stderr}");
        assert!(stopped.join("checkpoint.bin").exists(), "no checkpoint");
        assert!(
            !stopped.join("summary.json").exists(),
            "claims to be finished"
        );
        let step: u64 = stderr
            .split("(step ")
            .last()
            .and_then(|s| s.split(')').next())
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("no step in:\n{stderr}"));
        assert!(step > last_step, "step {step} after {last_step}");
        if last_step > 0 {
            assert_eq!(resumed_step(&stderr), Some(last_step), "{stderr}");
        }
        last_step = step;
    }
    let last = ok(&resume);
    let stderr = String::from_utf8_lossy(&last.stderr);
    assert_eq!(resumed_step(&stderr), Some(last_step), "{stderr}");
    assert_same_outputs(&whole, &stopped, "stopped by signals");
}
