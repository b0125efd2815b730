// Replays the inputs a fuzz target found, saved one a file under
// `tests/fuzz_regressions/<target>/` of the crate that `include!`s this file
// (`kernel/tests/fuzz_regressions.rs` and `ffi/tests/fuzz_regressions.rs`), so that they run in
// `cargo test` without cargo-fuzz. Trivial inputs go first (every target must take them),
// then the saved ones in name order; dot files are skipped.

fn replay(target: &str, check: fn(&[u8])) {
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fuzz_regressions")
        .join(target);
    let mut inputs: Vec<std::path::PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|entry| entry.unwrap().path())
        .filter(|path| {
            path.is_file() && !path.file_name().unwrap().to_string_lossy().starts_with('.')
        })
        .collect();
    inputs.sort();
    for trivial in [&[][..], &[0; 64][..], &[0xff; 64][..]] {
        check(trivial);
    }
    for path in inputs {
        let data = std::fs::read(&path).unwrap();
        eprintln!("{target}: {}", path.display());
        check(&data);
    }
}
