//! `shaketray paper`: every figure of the paper (Figs. 1, 2, 3, 4, 6) into one folder.
//!
//! The data go to `<out>/data/` (a run for Fig. 4, a sweep for each other figure), so an
//! interrupted `paper` resumes where it stopped. `--quick` runs the same pipeline on a
//! W = 20 cm tray for 30 s with coarser grids: a preview in a few minutes, not the
//! paper's protocol.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use serde::Serialize;

use crate::failure::Failure;
use crate::files::{read_json, write_json};
use crate::grid::{self, GridSpec, Preset};
use crate::maps::{self, MapArgs, Value};
use crate::plot::Format;
use crate::progress::{clock, Style};
use crate::run::{execute_with, Checkpointing, Start};
use crate::series::SeriesArgs;
use crate::setup::Setup;
use crate::summary::RunSummary;
use crate::sweep::{self, SweepOptions};

#[derive(Args, Debug, Clone)]
pub struct PaperArgs {
    /// Output folder
    #[arg(long, short, default_value = "paper-figures")]
    pub out: PathBuf,
    /// Coarser grids and shorter runs on a smaller tray: a few minutes on 2 cores
    #[arg(long)]
    pub quick: bool,
    /// Simulations run at once [default: all cores]
    #[arg(long, short)]
    pub jobs: Option<usize>,
    /// Figure formats
    #[arg(long, value_delimiter = ',', default_value = "png,svg")]
    pub format: Vec<Format>,
    /// No progress lines
    #[arg(long, short)]
    pub quiet: bool,
}

/// The settings of one mode.
struct Plan {
    two_d: Setup,
    one_d: Setup,
    fig4_snapshots: Vec<f64>,
    grids: Vec<(Preset, GridSpec, Setup)>,
}

fn plan(quick: bool) -> Plan {
    let mut two_d = Setup::paper(2);
    let mut one_d = Setup::paper(1);
    let mut fig4_snapshots = vec![0.0, 30.0, 60.0, 70.0];
    if quick {
        // A quarter of the tray (the same 1 cm Phi cells), 30 s; at W = 20 the parallel
        // stripes of (0.30, 0.25) form by t ~ 30 s.
        two_d.w = 20.0;
        two_d.cells = 20;
        two_d.t_end = 30.0;
        one_d.t_end = 50.0;
        one_d.tau = 25.0;
        fig4_snapshots = vec![0.0, 10.0, 20.0, 30.0];
    }
    let mut grids = Vec::new();
    for p in [Preset::Fig1, Preset::Fig2, Preset::Fig3, Preset::Fig6] {
        let mut base = if p == Preset::Fig6 {
            one_d.clone()
        } else {
            two_d.clone()
        };
        let mut spec = grid::preset(p, &mut base);
        if quick {
            let keep = |axis: usize, values: &[f64]| {
                let values = values.to_vec();
                move |pt: &Vec<f64>| values.iter().any(|v| (pt[axis] - v).abs() < 1e-9)
            };
            let coarse: Vec<f64> = (1..=8).map(|i| i as f64 / 10.0).collect();
            let decades = [0.01, 0.1, 1.0, 10.0];
            let n_l: Vec<f64> = (1..=10).map(|i| 2.0 * i as f64).collect();
            let n_s: Vec<f64> = (0..=8).map(|i| 4.0 * i as f64).collect();
            match p {
                Preset::Fig2 => {
                    spec.points.retain(keep(0, &coarse));
                    spec.points.retain(keep(1, &coarse));
                }
                Preset::Fig3 => {
                    spec.points.retain(keep(0, &decades));
                    spec.points.retain(keep(1, &decades));
                }
                Preset::Fig6 => {
                    spec.points.retain(keep(0, &n_l));
                    spec.points.retain(keep(1, &n_s));
                }
                Preset::Fig1 => {}
            }
            spec.name = format!("{}-quick", spec.name);
        }
        grids.push((p, spec, base));
    }
    Plan {
        two_d,
        one_d,
        fig4_snapshots,
        grids,
    }
}

/// Particle-steps of a plan, for the time estimate.
fn cost(plan: &Plan) -> f64 {
    let mut total = 0.0;
    let run = |s: &Setup| -> f64 {
        let Ok(p) = s.params() else { return 0.0 };
        let Ok(c) = s.counts(&p) else { return 0.0 };
        c.total() as f64 * s.end_step() as f64
    };
    total += run(&plan.two_d);
    for (_, spec, base) in &plan.grids {
        for pt in &spec.points {
            if let Ok((_, s)) = grid::point_setup(spec, base, pt) {
                total += run(&s);
            }
        }
    }
    total
}

#[derive(Serialize)]
struct PaperRecord {
    mode: String,
    note: String,
    figures: Vec<FigureRecord>,
    wall_time_s: f64,
    jobs: usize,
}

#[derive(Serialize)]
struct FigureRecord {
    figure: String,
    data: String,
    files: Vec<String>,
    wall_time_s: f64,
}

/// A whole 200 s run's cost per particle-step on one core, with a point on each core, over
/// both phase diagrams: on two otherwise idle cores the last quarter of the full-protocol
/// Fig. 2 sweep averaged 20.3 ns (7.0-28.3 ns a point) and the last fifth of Fig. 3 13.3 ns;
/// weighted by the figures' particle-steps (8.3e11 and 1.0e12), 16.5 ns
/// (docs/reproduction.md). The default case alone: 12.6 ns (docs/performance.md).
const NS_PER_PARTICLE_STEP: f64 = 17.0;

pub fn command(a: &PaperArgs) -> Result<(), Failure> {
    let jobs = match a.jobs {
        Some(0) => return Err(Failure::Usage("--jobs must be at least 1".into())),
        Some(j) => j,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let plan = plan(a.quick);
    let start = Instant::now();
    let estimate = cost(&plan) * NS_PER_PARTICLE_STEP * 1e-9 / jobs as f64;
    let note = if a.quick {
        format!(
            "quick mode: W = {} cm, T = {} s (1D: T = {} s, tau = {} s), grids coarsened \
             (Fig. 2 step 0.1, Fig. 3 decades, Fig. 6 every other N_L and every 4th N_S) — a \
             preview of the pipeline, not the paper's protocol",
            plan.two_d.w, plan.two_d.t_end, plan.one_d.t_end, plan.one_d.tau
        )
    } else {
        "full mode: the paper's protocol (W = 40 cm, T = 200 s, every grid point)".into()
    };
    let style = Style::detect(a.quiet);
    if style != Style::Quiet {
        eprintln!("{note}");
        eprintln!(
            "estimated {} on {jobs} cores at ~{NS_PER_PARTICLE_STEP} ns per particle-step (release build){}",
            clock(std::time::Duration::from_secs_f64(estimate)),
            if a.quick {
                ""
            } else {
                "; for a cluster, run the sweeps with --shard (docs/cluster.md)"
            }
        );
    }
    // Refuse a bad setup now rather than after the sweeps.
    plan.two_d.check()?;
    plan.two_d.params()?;
    let data = a.out.join("data");
    let mut figures = Vec::new();

    // Fig. 4 runs on its own thread beside the sweeps.
    let fig4_dir = data.join("fig4");
    let fig4_setup = plan.two_d.clone();
    let fig4_snaps = plan.fig4_snapshots.clone();
    let mut fig4_times = fig4_snaps.clone();
    fig4_times.push(fig4_setup.t_end);
    let fig4 = {
        let dir = fig4_dir.clone();
        let setup = fig4_setup.clone();
        let formats = a.format.clone();
        std::thread::spawn(move || -> Result<f64, Failure> {
            let t = Instant::now();
            let done = read_json::<RunSummary>(&dir.join("summary.json"))
                .map(|s| s.setup == setup)
                .unwrap_or(false);
            if !done {
                // A killed `paper` run picks Fig. 4 up from its last checkpoint.
                let resume = Checkpointing {
                    start: Start::Resume,
                    ..Checkpointing::default()
                };
                execute_with(&setup, Some(fig4_times), &dir, &formats, true, &resume)?;
            }
            Ok(t.elapsed().as_secs_f64())
        })
    };

    for (preset, spec, base) in &plan.grids {
        let t = Instant::now();
        let name = format!("{preset:?}").to_lowercase();
        let dir = data.join(&name);
        if style != Style::Quiet {
            eprintln!("--- {name}: {} points", spec.points.len());
        }
        sweep::execute(
            spec,
            base,
            &dir,
            &SweepOptions {
                jobs,
                shard: (1, 1),
                quiet: a.quiet,
                // A killed `paper` run continues its points in flight too.
                checkpoint_every: Some(std::time::Duration::from_secs(60)),
                checkpoint_every_steps: None,
                retry_errors: false,
            },
        )?;
        let mut files = Vec::new();
        match preset {
            Preset::Fig1 => {
                let fig = maps::states_figure(&dir, 2)?;
                files.extend(fig.save(&a.out.join("fig1"), &a.format)?);
            }
            Preset::Fig2 | Preset::Fig3 => {
                let regions = matches!(preset, Preset::Fig2);
                files.extend(map(&dir, None, regions, &a.out.join(&name), &a.format)?);
            }
            Preset::Fig6 => {
                files.extend(map(
                    &dir,
                    Some(Value::XAve),
                    false,
                    &a.out.join("fig6_x_ave"),
                    &a.format,
                )?);
                files.extend(map(
                    &dir,
                    Some(Value::Msd),
                    false,
                    &a.out.join("fig6_msd"),
                    &a.format,
                )?);
            }
        }
        figures.push(FigureRecord {
            figure: name.clone(),
            data: format!("data/{name}"),
            files: files.iter().map(|p| rel(&a.out, p)).collect(),
            wall_time_s: t.elapsed().as_secs_f64(),
        });
    }

    let fig4_wall = fig4
        .join()
        .map_err(|_| Failure::Io("the Fig. 4 run panicked".into()))??;
    let fig = crate::series::series_figure(&SeriesArgs {
        runs: vec![fig4_dir.clone()],
        snapshots: Some(fig4_snaps),
        no_snapshots: false,
        out: None,
        format: a.format.clone(),
    })?;
    let files = fig.save(&a.out.join("fig4"), &a.format)?;
    figures.insert(
        1,
        FigureRecord {
            figure: "fig4".into(),
            data: "data/fig4".into(),
            files: files.iter().map(|p| rel(&a.out, p)).collect(),
            wall_time_s: fig4_wall,
        },
    );
    let wall = start.elapsed().as_secs_f64();
    write_json(
        &a.out.join("paper.json"),
        &PaperRecord {
            mode: if a.quick { "quick" } else { "full" }.into(),
            note: note.clone(),
            figures,
            wall_time_s: wall,
            jobs,
        },
    )?;
    println!(
        "figures in {} ({} mode, {}): fig1, fig2, fig3, fig4, fig6_x_ave, fig6_msd",
        a.out.display(),
        if a.quick { "quick" } else { "full" },
        clock(std::time::Duration::from_secs_f64(wall))
    );
    if a.quick {
        println!("{note}");
    }
    Ok(())
}

fn rel(root: &Path, p: &Path) -> String {
    p.strip_prefix(root)
        .unwrap_or(p)
        .to_string_lossy()
        .into_owned()
}

/// A sweep's map; `regions`: with the paper's Fig. 2 regions outlined.
fn map(
    dir: &Path,
    value: Option<Value>,
    regions: bool,
    out: &Path,
    formats: &[Format],
) -> Result<Vec<PathBuf>, Failure> {
    let (fig, _) = maps::map_figure(&MapArgs {
        sweep: dir.to_path_buf(),
        value,
        range: None,
        out: None,
        format: formats.to_vec(),
        title: None,
        regions,
    })?;
    fig.save(out, formats)
}
