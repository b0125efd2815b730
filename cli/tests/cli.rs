//! Command tests of the `shaketray` binary on tiny systems (W = 8 cm, a few thousand
//! steps), so that they stay quick in a debug build.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{shaketray, BIN};

fn scratch(name: &str) -> PathBuf {
    common::scratch("cli", name)
}

/// The stdout of a run that must succeed.
fn ok(args: &[&str]) -> String {
    common::stdout(&common::ok(args))
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&fs::read_to_string(path).unwrap()).unwrap()
}

fn is_png(path: &Path) -> bool {
    fs::read(path).is_ok_and(|b| b.starts_with(b"\x89PNG\r\n\x1a\n") && b.len() > 1000)
}

/// File name -> bytes of the finished files in a folder (temporary files excluded).
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fs::read_dir(dir)
        .map(|entries| {
            entries
                .flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| !n.starts_with('.'))
                .map(|n| {
                    let bytes = fs::read(dir.join(&n)).unwrap();
                    (n, bytes)
                })
                .collect()
        })
        .unwrap_or_default()
}

const TINY_2D: &[&str] = &["--w", "8", "--cells", "8"];

/// A 6-point grid whose points take a fraction of a second each in debug.
fn tiny_sweep(out: &Path, extra: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = [
        "sweep",
        "--w",
        "8",
        "--cells",
        "8",
        "--t-end",
        "0.3",
        "--vary",
        "rho_l=0.1:0.3:0.1",
        "--vary",
        "rho_s=0.1,0.3",
        "--quiet",
        "--out",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    a.push(out.to_string_lossy().into_owned());
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

fn run_sweep(out: &Path, extra: &[&str]) -> String {
    let a = tiny_sweep(out, extra);
    ok(&a.iter().map(String::as_str).collect::<Vec<_>>())
}

#[test]
fn run_2d_writes_phi_snapshots_and_summary() {
    let dir = scratch("run2d");
    let out = dir.join("run");
    let o = out.to_str().unwrap();
    let mut args = vec![
        "run",
        "--t-end",
        "0.2",
        "--snapshots",
        "0,0.1",
        "--quiet",
        "--out",
        o,
    ];
    args.extend(TINY_2D);
    let stdout = ok(&args);
    assert!(stdout.contains("Phi_av"), "{stdout}");
    let csv = fs::read_to_string(out.join("phi.csv")).unwrap();
    let rows: Vec<(f64, f64)> = csv
        .lines()
        .skip(1)
        .map(|l| {
            let (t, p) = l.split_once(',').unwrap();
            (t.parse().unwrap(), p.parse().unwrap())
        })
        .collect();
    assert_eq!(rows.len(), 5, "samples at 0, 0.05, .., 0.2 s");
    assert!(rows.iter().all(|(_, p)| (-1.0..=1.0).contains(p)));
    let s = json(&out.join("summary.json"));
    assert_eq!(s["results"]["steps"], 2000);
    assert_eq!(s["counts"]["large"], 24);
    assert_eq!(s["setup"]["seed"], 1);
    let phi_av = s["results"]["phi_av"].as_f64().unwrap();
    assert!((-1.0..=1.0).contains(&phi_av));
    assert!(s["results"]["state_hash"]
        .as_str()
        .unwrap()
        .starts_with("0x"));
    assert!(s["performance"]["steps_per_second"].as_f64().unwrap() > 0.0);
    // Where the time went: the kernel's phases and the CLI's, within the wall time.
    let t = &s["timing"];
    let secs = |k: &str| t[k].as_f64().unwrap_or_else(|| panic!("timing.{k}"));
    assert!(secs("force_s") > 0.0 && secs("neighbour_s") > 0.0 && secs("integration_s") > 0.0);
    assert!(secs("placement_s") > 0.0 && secs("phi_s") > 0.0 && secs("output_s") > 0.0);
    let parts: f64 = [
        "placement_s",
        "neighbour_s",
        "force_s",
        "integration_s",
        "phi_s",
    ]
    .iter()
    .chain(&["meter_s", "output_s", "checkpoint_s", "other_s"])
    .map(|k| secs(k))
    .sum();
    assert!(
        (parts - secs("wall_s")).abs() < 1e-6 * secs("wall_s").max(1.0),
        "{t}"
    );
    assert!(is_png(&out.join("snapshots/t0000.0.png")));
    assert!(is_png(&out.join("snapshots/t0000.1.png")));
    // The same run again gives the same state.
    let again = dir.join("again");
    let mut args2 = args.clone();
    let last = args2.len() - TINY_2D.len() - 1;
    args2[last] = again.to_str().unwrap();
    ok(&args2);
    assert_eq!(
        json(&again.join("summary.json"))["results"],
        s["results"],
        "a run is deterministic"
    );
    // Phi(t) with snapshot panels, PNG and SVG.
    let fig = dir.join("fig4");
    ok(&["plot", "series", o, "--out", fig.to_str().unwrap()]);
    assert!(is_png(&fig.with_extension("png")));
    assert!(fs::read_to_string(fig.with_extension("svg"))
        .unwrap()
        .contains("<svg"));
}

#[test]
fn run_1d_writes_the_l_span_and_x_ave() {
    let dir = scratch("run1d");
    let o = dir.join("line");
    let o = o.to_str().unwrap();
    ok(&[
        "run", "--dim", "1", "--n-l", "5", "--n-s", "8", "--t-end", "0.5", "--tau", "0.25",
        "--quiet", "--out", o,
    ]);
    let s = json(&Path::new(o).join("summary.json"));
    let x = s["results"]["x_ave_l"].as_f64().unwrap();
    assert!(x > 0.5 && x < 2.0, "x_ave^L = {x}");
    assert!(s["results"]["msd"].as_f64().unwrap() >= 0.0);
    // Every step of [tau, T] is sampled: 2500..=5000.
    assert_eq!(s["results"]["window_steps_sampled"], 2501);
    let csv = fs::read_to_string(Path::new(o).join("line.csv")).unwrap();
    assert!(csv.starts_with("t_s,l_span_cm,l_spacing_cm,x_ave_l_so_far_cm\n"));
    assert_eq!(csv.lines().count(), 1 + 11);
    assert!(is_png(&Path::new(o).join("snapshots/t0000.5.png")));
}

#[test]
fn bad_arguments_give_a_message_and_a_non_zero_exit() {
    let dir = scratch("bad");
    let o = dir.join("x");
    let o = o.to_str().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (
            &["run", "--dt", "-1", "--out", o],
            "time step dt = -1 must be positive",
        ),
        (
            &["run", "--rho-l", "0.6", "--rho-s", "0.5", "--out", o],
            "rho_L + rho_S = 0.6 + 0.5 = 1.1",
        ),
        (
            &["run", "--e-ll", "1.5", "--out", o],
            "restitution e_LL = 1.5 is outside (0, 1]",
        ),
        (&["run", "--dim", "3"], "--dim"),
        (
            &["run", "--dim", "1", "--rho-l", "0.3", "--out", o],
            "area fractions are 2D",
        ),
        (&["run", "--t-end", "abc"], "invalid value"),
        (&["sweep", "--out", o], "say what to sweep"),
        (
            &["sweep", "--vary", "colour=1,2", "--out", o],
            "unknown sweep axis 'colour'",
        ),
        (
            &["sweep", "--vary", "rho_l=0.3:0.1:0.1", "--out", o],
            "bad axis values",
        ),
        (
            &["sweep", "--grid", "fig2", "--shard", "3/2", "--out", o],
            "--shard '3/2'",
        ),
        (
            &["sweep", "--grid", "fig7", "--out", o],
            "invalid value 'fig7'",
        ),
        (&["plot", "map", o], "cannot read"),
    ];
    for (args, message) in cases {
        let out = shaketray(args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} should fail");
        assert!(
            stderr.contains(message),
            "{args:?}: expected '{message}' in:\n{stderr}"
        );
    }
    // A grid point the kernel refuses is caught before anything runs.
    let out = shaketray(&["sweep", "--vary", "dt=1e-4,1e-2", "--out", o]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("point dt=0.01"));
}

#[test]
fn retry_errors_runs_again_only_the_points_that_stopped_with_an_error() {
    let dir = scratch("retry");
    let out = dir.join("sweep");
    let o = out.to_str().unwrap();
    // (0.5, 0.45) is past the hexagonal packing: the kernel refuses it, the other runs.
    let args = [
        "sweep",
        "--w",
        "6",
        "--t-end",
        "0.001",
        "--vary",
        "rho_l=0.5,0.1",
        "--vary",
        "rho_s=0.45",
        "--quiet",
        "--out",
        o,
    ];
    let summary = common::stdout(&common::ok(&args));
    assert!(
        summary.contains("1 stopped with a kernel error"),
        "{summary}"
    );
    assert!(summary.contains("--retry-errors"), "{summary}");
    let points = out.join("points");
    let failed = points.join("rho_l=0.5_rho_s=0.45.json");
    let mut record = json(&failed);
    assert_eq!(record["status"], "error");
    let message = record["message"].as_str().unwrap().to_string();
    assert!(message.contains("0.9069"), "{message}");
    // Mark the error's record, so that a rerun of the point shows.
    record["message"] = "marked".into();
    fs::write(&failed, serde_json::to_vec(&record).unwrap()).unwrap();
    let before = files(&points);

    // A plain rerun skips both points.
    let summary = common::stdout(&common::ok(&args));
    assert!(summary.contains("ran 0 points, skipped 2"), "{summary}");
    assert_eq!(files(&points), before);

    // --retry-errors runs the failed point again and leaves the finished one alone.
    let mut retry = args.to_vec();
    retry.push("--retry-errors");
    let summary = common::stdout(&common::ok(&retry));
    assert!(summary.contains("ran 1 points, skipped 1"), "{summary}");
    assert_eq!(json(&failed)["message"].as_str(), Some(message.as_str()));
    let after = files(&points);
    assert_eq!(
        after["rho_l=0.1_rho_s=0.45.json"],
        before["rho_l=0.1_rho_s=0.45.json"]
    );
}

#[test]
fn a_rerun_skips_finished_points_and_shards_merge_to_the_whole() {
    let dir = scratch("shards");
    let whole = dir.join("whole");
    run_sweep(&whole, &["--jobs", "2"]);
    let points = files(&whole.join("points"));
    assert_eq!(points.len(), 6);
    for bytes in points.values() {
        let p: serde_json::Value = serde_json::from_slice(bytes).unwrap();
        let phi = p["results"]["phi_av"].as_f64().unwrap();
        assert!((-1.0..=1.0).contains(&phi));
        assert!(p["phi_series"].as_array().unwrap().iter().all(|s| {
            let phi = s[1].as_f64().unwrap();
            (-1.0..=1.0).contains(&phi)
        }));
    }
    let csv = fs::read_to_string(whole.join("results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 7);
    assert!(csv.starts_with("rho_l,rho_s,status,"));

    // A rerun runs nothing and changes nothing.
    let again = run_sweep(&whole, &["--jobs", "2"]);
    assert!(again.contains("ran 0 points, skipped 6"), "{again}");
    assert_eq!(files(&whole.join("points")), points);

    // Shards in separate folders, merged; and shards into one folder.
    let (a, b) = (dir.join("a"), dir.join("b"));
    run_sweep(&a, &["--shard", "1/2", "--jobs", "1"]);
    run_sweep(&b, &["--shard", "2/2", "--jobs", "1"]);
    assert_eq!(files(&a.join("points")).len(), 3);
    let merged = dir.join("merged");
    ok(&[
        "merge",
        "--out",
        merged.to_str().unwrap(),
        a.to_str().unwrap(),
        b.to_str().unwrap(),
    ]);
    assert_eq!(files(&merged.join("points")), points);
    assert_eq!(fs::read_to_string(merged.join("results.csv")).unwrap(), csv);
    let shared = dir.join("shared");
    run_sweep(&shared, &["--shard", "2/3"]);
    run_sweep(&shared, &["--shard", "1/3"]);
    run_sweep(&shared, &["--shard", "3/3"]);
    assert_eq!(files(&shared.join("points")), points);
    assert_eq!(fs::read_to_string(shared.join("results.csv")).unwrap(), csv);

    // The same folder refuses a different sweep.
    let out = shaketray(&[
        "sweep",
        "--vary",
        "rho_l=0.2",
        "--vary",
        "rho_s=0.2",
        "--out",
        whole.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("holds a different sweep"));

    // A heat map of it.
    ok(&["plot", "map", whole.to_str().unwrap()]);
    assert!(is_png(&whole.join("map_phi_av.png")));
    assert!(whole.join("map_phi_av.svg").exists());
}

#[test]
fn a_killed_sweep_resumes_to_the_uninterrupted_result() {
    let dir = scratch("kill");
    let whole = dir.join("whole");
    run_sweep(&whole, &["--jobs", "2"]);
    let expected = files(&whole.join("points"));

    let killed = dir.join("killed");
    let args = tiny_sweep(&killed, &["--jobs", "1"]);
    let mut child = Command::new(BIN)
        .args(&args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while files(&killed.join("points")).is_empty() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no point finished"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let partial = files(&killed.join("points"));
    assert!(
        !partial.is_empty() && partial.len() < expected.len(),
        "killed after {} of {} points",
        partial.len(),
        expected.len()
    );
    // Whatever was finished is already final.
    for (name, bytes) in &partial {
        assert_eq!(Some(bytes), expected.get(name), "{name}");
    }
    let out = run_sweep(&killed, &["--jobs", "2"]);
    assert!(out.contains(&format!("skipped {}", partial.len())), "{out}");
    assert_eq!(files(&killed.join("points")), expected);
    assert_eq!(
        fs::read(killed.join("results.csv")).unwrap(),
        fs::read(whole.join("results.csv")).unwrap()
    );
}

#[test]
fn a_1d_sweep_reports_blocks_that_do_not_fit() {
    let dir = scratch("fit");
    let out = dir.join("line");
    let o = out.to_str().unwrap();
    let stdout = ok(&[
        "sweep", "--dim", "1", "--t-end", "0.4", "--tau", "0.2", "--vary", "n_l=3,18", "--vary",
        "n_s=4,10", "--quiet", "--out", o,
    ]);
    assert!(stdout.contains("1 do not fit"), "{stdout}");
    let p = json(&out.join("points/n_l=18_n_s=10.json"));
    assert_eq!(p["status"], "does_not_fit");
    assert!(p["message"]
        .as_str()
        .unwrap()
        .contains("needs 23 cm of line"));
    let p = json(&out.join("points/n_l=3_n_s=4.json"));
    assert_eq!(p["status"], "ok");
    assert!(p["results"]["x_ave_l"].as_f64().unwrap() > 0.0);
    ok(&["plot", "map", o, "--value", "msd", "--format", "png"]);
    assert!(is_png(&out.join("map_msd.png")));
}

#[test]
fn an_explicit_point_list_saves_states_and_draws_them() {
    let dir = scratch("states");
    let out = dir.join("two");
    let o = out.to_str().unwrap();
    ok(&[
        "sweep",
        "--w",
        "8",
        "--cells",
        "8",
        "--t-end",
        "0.1",
        "--point",
        "rho_l=0.3,rho_s=0.25",
        "--point",
        "rho_l=0.1,rho_s=0.4",
        "--save-states",
        "--quiet",
        "--out",
        o,
    ]);
    let state = fs::read_to_string(out.join("states/rho_l=0.3_rho_s=0.25.csv")).unwrap();
    assert!(state.starts_with("species,x_cm,y_cm,diameter_cm,vx_cm_s,vy_cm_s\n"));
    assert_eq!(state.lines().count(), 1 + 24 + 81);
    ok(&["plot", "states", o, "--format", "png"]);
    assert!(is_png(&out.join("states.png")));
    // A sweep without states says so.
    let bare = dir.join("bare");
    run_sweep(&bare, &[]);
    let r = shaketray(&["plot", "states", bare.to_str().unwrap()]);
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("without --save-states"));
}
