//! Helpers shared by the CLI's integration tests: the binary, scratch folders, runs that
//! must succeed, and folder contents to compare byte for byte.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::ffi::OsStr;
use std::fmt::Debug;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub const BIN: &str = env!("CARGO_BIN_EXE_shaketray");

/// An empty folder of its own for test `name` of `suite`, in the system's temporary folder.
pub fn scratch(suite: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("shaketray-{suite}-{name}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

/// Run the binary with `args`.
pub fn shaketray<S: AsRef<OsStr>>(args: &[S]) -> Output {
    Command::new(BIN).args(args).output().expect("runs")
}

/// Run the binary with `args`; it must succeed (its stderr is shown if not).
pub fn ok<S: AsRef<OsStr> + Debug>(args: &[S]) -> Output {
    let out = shaketray(args);
    assert!(
        out.status.success(),
        "shaketray {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

pub fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Relative path -> bytes of every file under `dir` (none if it does not exist), the
/// temporary files of atomic writes included.
pub fn everything(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p.strip_prefix(root).unwrap().to_string_lossy().into_owned();
                out.insert(rel, fs::read(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    if dir.exists() {
        walk(dir, dir, &mut out);
    }
    out
}

/// [`everything`] but the temporary files (whose names start with '.').
pub fn finished_files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    everything(dir)
        .into_iter()
        .filter(|(k, _)| !k.rsplit('/').next().unwrap_or(k).starts_with('.'))
        .collect()
}
