//! `shaketray plot series`: Phi(t) (or the 1D L spacing) of one or more runs, with the
//! snapshot panels of the first (the paper's Fig. 4).

use std::path::PathBuf;

use clap::Args;

use crate::failure::Failure;
use crate::files::{read_csv, read_json};
use crate::plot::{Curve, Figure, Format, Series};
use crate::snapshots::{read_snapshot_csv, snapshot_of, SnapshotEntry};
use crate::style::fmt_t;
use crate::summary::{RunSummary, SUMMARY};

#[derive(Args, Debug, Clone)]
pub struct SeriesArgs {
    /// Run folders (each with summary.json and phi.csv or line.csv)
    #[arg(required = true)]
    pub runs: Vec<PathBuf>,
    /// Snapshot panels of the first run at these times, s (comma-separated; those the
    /// run saved) [default: every saved snapshot before T, up to 5]
    #[arg(long, value_delimiter = ',')]
    pub snapshots: Option<Vec<f64>>,
    /// No snapshot panels
    #[arg(long)]
    pub no_snapshots: bool,
    /// Output file without extension [default: <first run>/series]
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    #[arg(long, value_delimiter = ',', default_value = "png,svg")]
    pub format: Vec<Format>,
}

pub fn series_command(a: &SeriesArgs) -> Result<(), Failure> {
    let fig = series_figure(a)?;
    let base = a.out.clone().unwrap_or_else(|| a.runs[0].join("series"));
    for p in fig.save(&base, &a.format)? {
        println!("{}", p.display());
    }
    Ok(())
}

pub fn series_figure(a: &SeriesArgs) -> Result<Figure, Failure> {
    let mut curves = Vec::new();
    let mut first: Option<RunSummary> = None;
    for dir in &a.runs {
        let summary: RunSummary = read_json(&dir.join(SUMMARY))?;
        let (_, rows) = read_csv(&dir.join(&summary.series))?;
        let col = if summary.setup.dimension == 2 { 1 } else { 2 };
        let s = &summary.setup;
        let label = if s.dimension == 2 {
            format!(
                "{}: {} L + {} S, seed {}",
                dir.file_name()
                    .map(|n| n.to_string_lossy().to_string())
                    .unwrap_or_default(),
                summary.counts.large,
                summary.counts.small,
                s.seed
            )
        } else {
            format!(
                "N_L = {}, N_S = {}",
                summary.counts.large, summary.counts.small
            )
        };
        curves.push(Curve {
            label,
            points: rows
                .iter()
                .filter(|r| r.len() > col && r[col].is_finite())
                .map(|r| (r[0], r[col]))
                .collect(),
        });
        if first.is_none() {
            first = Some(summary);
        }
    }
    let first = first.expect("at least one run");
    let two_d = first.setup.dimension == 2;
    let mut snaps = Vec::new();
    if !a.no_snapshots {
        let wanted: Vec<&SnapshotEntry> = match &a.snapshots {
            Some(ts) => ts
                .iter()
                .map(|t| {
                    first
                        .snapshots
                        .iter()
                        .find(|e| (e.t - t).abs() < 1e-6)
                        .ok_or_else(|| {
                            Failure::Usage(format!(
                                "{} has no snapshot at t = {t} s (it has {:?})",
                                a.runs[0].display(),
                                first.snapshots.iter().map(|e| e.t).collect::<Vec<_>>()
                            ))
                        })
                })
                .collect::<Result<_, _>>()?,
            None => first
                .snapshots
                .iter()
                .filter(|e| e.t < first.setup.t_end || first.snapshots.len() <= 5)
                .take(5)
                .collect(),
        };
        for e in wanted {
            let particles = read_snapshot_csv(&a.runs[0].join(&e.csv))?;
            snaps.push((
                e.t,
                snapshot_of(&first.setup, &particles, format!("t = {} s", fmt_t(e.t))),
            ));
        }
    }
    let s = &first.setup;
    let title = if two_d {
        match (s.rho_l, s.rho_s) {
            (Some(l), Some(r)) => format!("Φ(t) at (ρ_L, ρ_S) = ({l:.2}, {r:.2}), W = {} cm", s.w),
            _ => format!(
                "Φ(t), {} L + {} S, W = {} cm",
                first.counts.large, first.counts.small, s.w
            ),
        }
    } else {
        format!("1D: L spacing, W = {} cm", s.w)
    };
    Ok(Figure::Series(Series {
        title,
        y_label: if two_d {
            "Φ(t)".into()
        } else {
            "L spacing (cm)".into()
        },
        curves,
        y_range: if two_d { Some((-1.0, 1.0)) } else { None },
        snapshots: snaps,
    }))
}
