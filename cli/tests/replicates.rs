//! `shaketray plot replicates`: the seed scatter of a sweep with a replicate axis, on tiny
//! sweeps (W = 8 cm, T = 0.1 s) that run in seconds in a debug build. The SVG's text and
//! circles say what was drawn; the PNG is checked for its size.

use std::fs;
use std::path::Path;

mod common;
use common::{ok, scratch, shaketray, stderr};

/// Run a tiny 2D sweep into `out` with these extra arguments (its points or axes).
fn tiny_sweep(out: &Path, points: &[&str]) {
    let mut args = vec![
        "sweep", "--w", "8", "--cells", "8", "--t-end", "0.1", "--quiet",
    ];
    args.extend_from_slice(points);
    args.extend_from_slice(&["--out", out.to_str().unwrap()]);
    ok(&args);
}

/// `plot replicates SWEEP --format FORMATS --out OUT`, which must succeed; its stdout.
fn plot_replicates(sweep: &Path, out: &Path, formats: &str) -> String {
    common::stdout(&ok(&[
        "plot",
        "replicates",
        sweep.to_str().unwrap(),
        "--format",
        formats,
        "--out",
        out.to_str().unwrap(),
    ]))
}

/// Width and height from a PNG's header.
fn png_size(path: &Path) -> (u32, u32) {
    let b = fs::read(path).unwrap();
    assert!(
        b.starts_with(b"\x89PNG\r\n\x1a\n"),
        "{} is no PNG",
        path.display()
    );
    let be = |i: usize| u32::from_be_bytes(b[i..i + 4].try_into().unwrap());
    (be(16), be(20))
}

/// The texts of an SVG, one per <text> element, trimmed.
fn svg_texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| {
            let body = &t[t.find('>')? + 1..t.find("</text>")?];
            Some(body.trim().to_string())
        })
        .collect()
}

/// How many of a sweep's point files finished with a Phi_av.
fn seeds_with_phi(sweep: &Path) -> usize {
    fs::read_dir(sweep.join("points"))
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".json"))
        .map(|e| {
            let v: serde_json::Value =
                serde_json::from_str(&fs::read_to_string(e.path()).unwrap()).unwrap();
            v["status"] == "ok" && v["results"]["phi_av"].is_number()
        })
        .filter(|ok| *ok)
        .count()
}

#[test]
fn a_row_per_state_a_dot_per_seed_and_the_paper_regions() {
    let dir = scratch("replicates", "rows");
    let sweep = dir.join("sweep");
    // (c)/(d)'s shared diagonal first in the sweep, then region (a).
    tiny_sweep(
        &sweep,
        &[
            "--point",
            "rho_l=0.3,rho_s=0.25,replicate=1",
            "--point",
            "rho_l=0.3,rho_s=0.25,replicate=2",
            "--point",
            "rho_l=0.1,rho_s=0.65,replicate=1",
            "--point",
            "rho_l=0.1,rho_s=0.65,replicate=2",
        ],
    );
    // A seed not run yet: its state shows the one it has.
    fs::remove_file(sweep.join("points/rho_l=0.1_rho_s=0.65_replicate=2.json")).unwrap();
    let seeds = seeds_with_phi(&sweep);
    assert_eq!(seeds, 3, "the three tiny runs left should finish");
    let said = plot_replicates(&sweep, &dir.join("scatter"), "png,svg");
    assert_eq!(
        said.lines().collect::<Vec<_>>(),
        [
            dir.join("scatter.png").to_str().unwrap(),
            dir.join("scatter.svg").to_str().unwrap()
        ]
    );
    let (w, h) = png_size(&dir.join("scatter.png"));
    assert!(
        w >= 900 && (150..300).contains(&h),
        "{w} x {h} for two rows"
    );
    let svg = fs::read_to_string(dir.join("scatter.svg")).unwrap();
    let texts = svg_texts(&svg);
    let has = |t: &str| texts.iter().any(|x| x == t);
    for t in [
        "Φ_av over seeds: W = 8 cm, T = 0.1 s",
        "3 of 4 points run",
        "Φ_av",
        "(a)",
        "(c)",
        "(d)",
        "one seed",
        "their mean",
    ] {
        assert!(has(t), "no text {t:?} in {texts:?}");
    }
    // Region (a) sorts before (c); the row of the seed not run says so.
    let row = |label: &str| texts.iter().position(|x| x == label).unwrap();
    assert!(row("(0.10, 0.65)") < row("(0.30, 0.25)"), "{texts:?}");
    assert!(
        texts
            .iter()
            .any(|x| x.ends_with("· 1 of 2 seeds") && !x.contains("sd")),
        "{texts:?}"
    );
    assert_eq!(
        texts.iter().filter(|x| x.starts_with("mean ")).count(),
        1,
        "one state has two seeds: {texts:?}"
    );
    // A dot per seed that finished, and one in the legend.
    assert_eq!(svg.matches("<circle").count(), seeds + 1);
}

#[test]
fn other_axes_are_labelled_by_name_without_regions() {
    let dir = scratch("replicates", "other-axes");
    let sweep = dir.join("sweep");
    tiny_sweep(
        &sweep,
        &["--vary", "mu_l=0.1,1", "--vary", "replicate=1:2:1"],
    );
    plot_replicates(&sweep, &dir.join("scatter"), "svg");
    assert!(!dir.join("scatter.png").exists());
    let svg = fs::read_to_string(dir.join("scatter.svg")).unwrap();
    let texts = svg_texts(&svg);
    assert!(texts.iter().any(|t| t == "mu_l=0.1"), "{texts:?}");
    assert!(texts.iter().any(|t| t == "mu_l=1"), "{texts:?}");
    // The paper's regions hold at its friction only: no letters, no bands in the legend.
    assert!(
        !texts
            .iter()
            .any(|t| t.starts_with('(') || t.contains("paper")),
        "{texts:?}"
    );
    assert!(texts.iter().any(|t| t == "4 of 4 points run"), "{texts:?}");
}

#[test]
fn a_sweep_without_replicates_is_refused_naming_its_axes() {
    let dir = scratch("replicates", "refused");
    let sweep = dir.join("sweep");
    tiny_sweep(&sweep, &["--point", "rho_l=0.3,rho_s=0.25"]);
    let r = shaketray(&["plot", "replicates", sweep.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(2));
    let e = stderr(&r);
    assert!(e.contains("needs a sweep with a replicate axis"), "{e}");
    assert!(e.contains("has the axes rho_l, rho_s"), "{e}");
    assert!(!sweep.join("replicates.png").exists());
}
