//! The committed header `include/shaketray.h` is what cbindgen generates from the crate
//! now. Regenerate it after changing the ABI:
//!
//!     SHAKETRAY_BLESS=1 cargo test -p shaketray-ffi --test header

use std::path::Path;

#[test]
fn committed_header_is_what_cbindgen_generates() {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(crate_dir.join("cbindgen.toml")).unwrap();
    // Parse the one source file that holds the ABI (no `cargo metadata`, which could wait
    // on locks while the test suite runs).
    let bindings = cbindgen::Builder::new()
        .with_config(config)
        .with_src(crate_dir.join("src/lib.rs"))
        .generate()
        .expect("cbindgen could not generate the header");
    let mut generated = Vec::new();
    bindings.write(&mut generated);
    let generated = String::from_utf8(generated).unwrap();

    let header = crate_dir.join("../include/shaketray.h");
    if std::env::var_os("SHAKETRAY_BLESS").is_some_and(|v| v == "1") {
        std::fs::write(&header, &generated).unwrap();
        return;
    }
    let committed = std::fs::read_to_string(&header).unwrap_or_default();
    if committed != generated {
        let first = committed
            .lines()
            .zip(generated.lines())
            .position(|(a, b)| a != b)
            .unwrap_or(committed.lines().count().min(generated.lines().count()));
        panic!(
            "include/shaketray.h is stale (first difference at line {}). Regenerate it with\n    \
             SHAKETRAY_BLESS=1 cargo test -p shaketray-ffi --test header",
            first + 1
        );
    }
}
