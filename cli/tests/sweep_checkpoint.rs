//! Checkpoints of `shaketray sweep`: a sweep stopped by SIGTERM (what Slurm sends at a
//! time limit or on preemption) or killed outright saves or keeps its points in flight in
//! `checkpoints/<key>/`, and a rerun continues them from there (not from t = 0) and ends
//! with the point files, `results.csv` and `sweep.json` of the sweep never interrupted,
//! byte for byte, leaving no checkpoint behind. A damaged checkpoint is refused and
//! nothing changes.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{everything, BIN};

fn scratch(name: &str) -> PathBuf {
    common::scratch("sweepck", name)
}

/// Four 2D points of 20,000 steps (about 0.4 to 1.7 s each in a debug build).
fn sweep_args(out: &Path, jobs: usize, extra: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = [
        "sweep",
        "--w",
        "8",
        "--cells",
        "8",
        "--t-end",
        "2",
        "--vary",
        "rho_l=0.1,0.3",
        "--vary",
        "rho_s=0.1,0.3",
        "--quiet",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    a.extend(extra.iter().map(|s| s.to_string()));
    a.extend(["--jobs".into(), jobs.to_string(), "--out".into()]);
    a.push(out.to_string_lossy().into_owned());
    a
}

fn run(args: &[String]) -> Output {
    common::shaketray(args)
}

/// The stderr of a run that must succeed (a sweep's progress and resume lines).
fn ok(args: &[String]) -> String {
    common::stderr(&common::ok(args))
}

/// What must not depend on interruptions: the point files, results.csv and sweep.json
/// (not the temporary files a killed writer leaves, whose names start with '.').
fn results(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    everything(dir)
        .into_iter()
        .filter(|(k, _)| {
            (k.starts_with("points/") && !k.starts_with("points/."))
                || k == "results.csv"
                || k == "sweep.json"
        })
        .collect()
}

/// The points that hold a checkpoint in `dir`.
fn checkpointed(dir: &Path) -> Vec<String> {
    let mut keys: Vec<String> = fs::read_dir(dir.join("checkpoints"))
        .map(|d| {
            d.flatten()
                .filter(|e| e.path().join("checkpoint.bin").is_file())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    keys.sort();
    keys
}

/// Start `args` and wait until some point has saved a checkpoint (so it is mid-run).
fn start_until_checkpoint(args: &[String], dir: &Path) -> Child {
    let mut child = Command::new(BIN)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while checkpointed(dir).is_empty() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the sweep ended before any checkpoint"
        );
        assert!(start.elapsed() < Duration::from_secs(60), "no checkpoint");
        std::thread::sleep(Duration::from_millis(5));
    }
    child
}

/// The rerun continues exactly the points that hold a checkpoint, each from its step.
fn assert_resumes(stderr: &str, keys: &[String]) {
    let resumed: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("resuming "))
        .collect();
    assert_eq!(resumed.len(), keys.len(), "{stderr}");
    for k in keys {
        assert!(
            resumed
                .iter()
                .any(|l| l.starts_with(&format!("resuming {k} from its checkpoint at t = "))),
            "{k} did not resume:\n{stderr}"
        );
    }
}

#[test]
fn a_signalled_sweep_saves_its_points_in_flight_and_a_rerun_ends_as_the_whole_sweep() {
    let dir = scratch("term");
    let whole = dir.join("whole");
    ok(&sweep_args(&whole, 2, &[]));
    let expected = results(&whole);
    assert_eq!(
        expected.keys().filter(|k| k.starts_with("points/")).count(),
        4
    );
    assert!(!whole.join("checkpoints").exists());

    // SIGTERM while points run: each saves a checkpoint at its next sample and the sweep
    // stops with 143, having started no new point.
    let cut = dir.join("cut");
    let args = sweep_args(&cut, 2, &["--checkpoint-every-steps", "3000"]);
    let child = start_until_checkpoint(&args, &cut);
    let status = Command::new("kill")
        .args(["-s", "TERM", &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(143), "{stderr}");
    assert!(stderr.contains("stopped: SIGTERM: "), "{stderr}");
    assert!(
        stderr.contains("run the same command again to continue"),
        "{stderr}"
    );
    let keys = checkpointed(&cut);
    assert!(!keys.is_empty() && keys.len() <= 2, "{keys:?}");
    for k in &keys {
        assert!(
            !cut.join("points").join(format!("{k}.json")).exists(),
            "{k}"
        );
        assert!(stderr.contains(&format!("{k} at t = ")), "{k}: {stderr}");
        assert!(cut
            .join("checkpoints")
            .join(k)
            .join("phi_series.csv")
            .is_file());
    }
    // What finished is final already.
    for (name, bytes) in results(&cut) {
        if name.starts_with("points/") {
            assert_eq!(Some(&bytes), expected.get(&name), "{name}");
        }
    }

    // A damaged checkpoint is refused and nothing changes. (keys[0] is the first unfinished
    // point in grid order, which the one worker takes first.)
    let victim = cut
        .join("checkpoints")
        .join(&keys[0])
        .join("checkpoint.bin");
    let good = fs::read(&victim).unwrap();
    let mut bad = good.clone();
    let at = bad.len() / 2;
    bad[at] ^= 0x20;
    fs::write(&victim, &bad).unwrap();
    let before = everything(&cut);
    let out = run(&sweep_args(&cut, 1, &[]));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains(&format!("cannot continue point {}", keys[0]))
            && stderr.contains("checksum mismatch")
            && stderr.contains("nothing was changed"),
        "{stderr}"
    );
    let after = everything(&cut);
    assert!(
        after == before,
        "a refused checkpoint changed the folder: {:?} -> {:?}",
        before.keys().collect::<Vec<_>>(),
        after.keys().collect::<Vec<_>>()
    );
    fs::write(&victim, &good).unwrap();

    // The rerun (without the checkpoint flag, which does not count) continues them.
    let stderr = ok(&sweep_args(&cut, 2, &[]));
    assert_resumes(&stderr, &keys);
    assert_eq!(results(&cut), expected);
    assert!(
        !cut.join("checkpoints").exists(),
        "a checkpoint was left behind"
    );
    let again = ok(&sweep_args(&cut, 2, &[]));
    assert!(!again.contains("resuming"), "{again}");
}

#[test]
fn a_killed_sweep_continues_its_points_from_their_last_checkpoints() {
    let dir = scratch("kill");
    let whole = dir.join("whole");
    ok(&sweep_args(&whole, 1, &[]));
    let expected = results(&whole);

    // SIGKILL: no chance to save; the periodic checkpoints are what is left.
    let cut = dir.join("cut");
    let args = sweep_args(&cut, 2, &["--checkpoint-every-steps", "2000"]);
    let mut child = start_until_checkpoint(&args, &cut);
    child.kill().unwrap();
    child.wait().unwrap();
    // (A kill right after a point file was written leaves that point's checkpoint, which
    // the rerun only removes.)
    let keys: Vec<String> = checkpointed(&cut)
        .into_iter()
        .filter(|k| !cut.join("points").join(format!("{k}.json")).exists())
        .collect();
    assert!(!keys.is_empty());
    // Sharded reruns into the same folder: each continues the checkpoints of its points.
    let mut stderr = ok(&sweep_args(&cut, 2, &["--shard", "1/2"]));
    stderr += &ok(&sweep_args(&cut, 2, &["--shard", "2/2"]));
    assert_resumes(&stderr, &keys);
    assert_eq!(results(&cut), expected);
    assert!(
        !cut.join("checkpoints").exists(),
        "a checkpoint was left behind"
    );
}
