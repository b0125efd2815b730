//! `shaketray plot replicates`: the seed scatter of a sweep with a `replicate` axis. Its
//! points are grouped into states (the points that differ only in `replicate`), and each
//! state is a row of Phi_av dots, one per seed, with their mean and, at the paper's
//! regions of Fig. 2, the Phi_av the paper reports there.

use std::path::PathBuf;

use clap::Args;

use crate::failure::Failure;
use crate::files::read_json;
use crate::grid::{spec_of, Manifest};
use crate::maps::{regions_of, PaperRegion, PAPER_REGIONS};
use crate::plot::{Figure, Format};
use crate::point::{point_path, PointResult};
use crate::scatter::{Strip, Strips};
use crate::style::fmt_num;

#[derive(Args, Debug, Clone)]
pub struct ReplicatesArgs {
    /// Sweep folder with a replicate axis (--vary replicate=1:4:1, or --point
    /// ...,replicate=R)
    pub sweep: PathBuf,
    /// Output file without extension [default: <sweep>/replicates]
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    #[arg(long, value_delimiter = ',', default_value = "png,svg")]
    pub format: Vec<Format>,
    /// Title [default: from the sweep]
    #[arg(long)]
    pub title: Option<String>,
}

/// What one point of the sweep gave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Seed {
    Phi(f64),
    /// Finished without a Phi_av (the kernel refused or stopped the run).
    Failed,
    /// Not run yet.
    Missing,
}

/// The points of a sweep that differ only in their replicate.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    /// The point's values on every axis but `replicate`, in axis order.
    pub values: Vec<f64>,
    /// (replicate, what it gave), in sweep order.
    pub seeds: Vec<(f64, Seed)>,
}

impl State {
    pub fn phis(&self) -> Vec<f64> {
        self.seeds
            .iter()
            .filter_map(|(_, s)| match s {
                Seed::Phi(v) => Some(*v),
                _ => None,
            })
            .collect()
    }

    pub fn mean(&self) -> Option<f64> {
        let phis = self.phis();
        (!phis.is_empty()).then(|| phis.iter().sum::<f64>() / phis.len() as f64)
    }

    /// The sample standard deviation (as scripts/regions.py prints it), with two seeds or more.
    pub fn sd(&self) -> Option<f64> {
        let phis = self.phis();
        let mean = self.mean()?;
        (phis.len() > 1).then(|| {
            let ss: f64 = phis.iter().map(|v| (v - mean) * (v - mean)).sum();
            (ss / (phis.len() - 1) as f64).sqrt()
        })
    }

    fn count(&self, what: fn(&Seed) -> bool) -> usize {
        self.seeds.iter().filter(|(_, s)| what(s)).count()
    }
}

/// The index of the `replicate` axis, or why a sweep has no seed scatter.
pub fn replicate_axis(axes: &[String], sweep: &str) -> Result<usize, Failure> {
    axes.iter().position(|a| a == "replicate").ok_or_else(|| {
        Failure::Usage(format!(
            "plot replicates needs a sweep with a replicate axis (--vary replicate=1:4:1, or \
             --point ...,replicate=R); {sweep} has the axes {}",
            if axes.is_empty() {
                "(none)".into()
            } else {
                axes.join(", ")
            }
        ))
    })
}

/// Group points (values on every axis, what each gave) into states, in the order each state
/// first appears; `replicate` is the index of the replicate axis.
pub fn group_states(replicate: usize, points: &[(Vec<f64>, Seed)]) -> Vec<State> {
    let mut states: Vec<State> = Vec::new();
    for (p, seed) in points {
        let values: Vec<f64> = p
            .iter()
            .enumerate()
            .filter(|&(i, _)| i != replicate)
            .map(|(_, v)| *v)
            .collect();
        let r = p.get(replicate).copied().unwrap_or(f64::NAN);
        match states.iter_mut().find(|s| s.values == values) {
            Some(s) => s.seeds.push((r, *seed)),
            None => states.push(State {
                values,
                seeds: vec![(r, *seed)],
            }),
        }
    }
    states
}

/// What a state's row says beside it: mean and spread, and what is missing.
fn remark(s: &State) -> String {
    let (ok, n) = (s.phis().len(), s.seeds.len());
    let failed = s.count(|x| *x == Seed::Failed);
    let mut out = match (s.mean(), s.sd()) {
        (Some(m), Some(sd)) => format!("mean {m:+.2}, sd {sd:.2}"),
        (Some(m), None) => format!("{m:+.2}"),
        (None, _) => format!("none of {n} seeds finished"),
    };
    if ok > 0 && ok < n {
        out.push_str(&format!(" · {ok} of {n} seeds"));
    }
    if failed > 0 {
        out.push_str(&format!(", {failed} failed"));
    }
    out
}

pub fn replicates_command(a: &ReplicatesArgs) -> Result<(), Failure> {
    let fig = replicates_figure(a)?;
    let base = a.out.clone().unwrap_or_else(|| a.sweep.join("replicates"));
    for p in fig.save(&base, &a.format)? {
        println!("{}", p.display());
    }
    Ok(())
}

pub fn replicates_figure(a: &ReplicatesArgs) -> Result<Figure, Failure> {
    let m: Manifest = read_json(&a.sweep.join("sweep.json"))?;
    let spec = spec_of(&m);
    let shown = a.sweep.display().to_string();
    let replicate = replicate_axis(&spec.axes, &shown)?;
    if m.base.dimension != 2 {
        return Err(Failure::Usage(format!(
            "plot replicates draws Phi_av, which a 1D sweep does not measure; {shown} is 1D"
        )));
    }
    let mut present = 0;
    let points: Vec<(Vec<f64>, Seed)> = spec
        .points
        .iter()
        .zip(&m.points)
        .map(|(p, key)| {
            let seed = match read_json::<PointResult>(&point_path(&a.sweep, key)) {
                Err(_) => Seed::Missing,
                Ok(r) => {
                    present += 1;
                    match (r.status.as_str(), r.results.and_then(|res| res.phi_av)) {
                        ("ok", Some(v)) => Seed::Phi(v),
                        _ => Seed::Failed,
                    }
                }
            };
            (p.clone(), seed)
        })
        .collect();
    let mut states = group_states(replicate, &points);
    let others: Vec<&str> = spec
        .axes
        .iter()
        .enumerate()
        .filter(|&(i, _)| i != replicate)
        .map(|(_, n)| n.as_str())
        .collect();
    let b = &m.base;
    // (rho_L, rho_S) of a state: its own values, or the base setup's where not an axis.
    let rho = |s: &State| -> Option<(f64, f64)> {
        let axis = |name: &str, base: Option<f64>| match others.iter().position(|n| *n == name) {
            Some(i) => Some(s.values[i]),
            None => base.filter(|_| b.n_l.is_none() && b.n_s.is_none()),
        };
        Some((axis("rho_l", b.rho_l)?, axis("rho_s", b.rho_s)?))
    };
    // The paper's regions speak of (rho_L, rho_S) at its other parameters: a sweep that
    // varies anything else gets no regions.
    let with_regions = others.iter().all(|n| matches!(*n, "rho_l" | "rho_s"));
    let regions = |s: &State| -> Vec<&'static PaperRegion> {
        match rho(s) {
            Some((l, r)) if with_regions => regions_of(l, r).collect(),
            _ => Vec::new(),
        }
    };
    let first_region = |s: &State| {
        let first = *regions(s).first()?;
        PAPER_REGIONS.iter().position(|p| p.label == first.label)
    };
    if with_regions {
        // By region (the first that holds it; none last), then rho_L, rho_S.
        let order = |s: &State| {
            let (l, r) = rho(s).unwrap_or((f64::NAN, f64::NAN));
            (first_region(s).unwrap_or(usize::MAX), l, r)
        };
        states.sort_by(|x, y| {
            let (a, b) = (order(x), order(y));
            a.0.cmp(&b.0)
                .then(a.1.total_cmp(&b.1))
                .then(a.2.total_cmp(&b.2))
        });
    }
    let label = |s: &State| -> String {
        let mut parts = Vec::new();
        let rho_axis = others.iter().any(|n| matches!(*n, "rho_l" | "rho_s"));
        if let Some((l, r)) = rho(s).filter(|_| rho_axis || others.is_empty()) {
            parts.push(format!("({l:.2}, {r:.2})"));
        }
        for (name, v) in others.iter().zip(&s.values) {
            if !(rho_axis && matches!(*name, "rho_l" | "rho_s")) {
                parts.push(format!("{name}={}", fmt_num(*v)));
            }
        }
        if parts.is_empty() {
            "the base setup".into()
        } else {
            parts.join(", ")
        }
    };
    let rows = states
        .iter()
        .map(|s| {
            let held = regions(s);
            Strip {
                label: label(s),
                tags: held
                    .iter()
                    .map(|r| (r.label.to_string(), r.colour))
                    .collect(),
                values: s.phis(),
                mean: s.mean(),
                bands: held.iter().map(|r| (r.expected, r.colour)).collect(),
                remark: remark(s),
                group: first_region(s).map_or(0, |i| i + 1),
            }
        })
        .collect();
    let mut where_ = format!("W = {} cm, T = {} s", b.w, b.t_end);
    if others.is_empty() {
        if let Some((l, r)) = states.first().and_then(rho) {
            where_ = format!("(ρ_L, ρ_S) = ({l}, {r}), {where_}");
        }
    }
    Ok(Figure::Strips(Strips {
        title: a
            .title
            .clone()
            .unwrap_or_else(|| format!("Φ_av over seeds: {where_}")),
        value_label: "Φ_av".into(),
        range: (-1.0, 1.0),
        rows,
        note: format!("{present} of {} points run", m.points.len()),
        band_legend: if with_regions {
            "the paper's Φ_av in its region (MODEL.md section 7)".into()
        } else {
            String::new()
        },
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_group_into_states_with_their_seeds_and_mean() {
        // Axes rho_l, replicate, rho_s: the replicate axis need not be last.
        let points = vec![
            (vec![0.3, 1.0, 0.25], Seed::Phi(0.5)),
            (vec![0.1, 1.0, 0.65], Seed::Phi(0.0)),
            (vec![0.3, 2.0, 0.25], Seed::Phi(0.25)),
            (vec![0.1, 2.0, 0.65], Seed::Failed),
            (vec![0.3, 3.0, 0.25], Seed::Phi(-0.15)),
            (vec![0.1, 3.0, 0.65], Seed::Missing),
        ];
        let states = group_states(1, &points);
        assert_eq!(states.len(), 2);
        assert_eq!(states[0].values, [0.3, 0.25]);
        assert_eq!(
            states[0].seeds,
            [
                (1.0, Seed::Phi(0.5)),
                (2.0, Seed::Phi(0.25)),
                (3.0, Seed::Phi(-0.15))
            ]
        );
        assert_eq!(states[0].phis(), [0.5, 0.25, -0.15]);
        let mean = states[0].mean().unwrap();
        assert!((mean - 0.2).abs() < 1e-12, "{mean}");
        // Sample sd of 0.5, 0.25, -0.15 about 0.2: sqrt((0.09 + 0.0025 + 0.1225) / 2).
        assert!((states[0].sd().unwrap() - 0.107_5f64.sqrt()).abs() < 1e-12);
        assert_eq!(remark(&states[0]), "mean +0.20, sd 0.33");
        // A state with a failed and a missing seed shows the one it has.
        assert_eq!(states[1].values, [0.1, 0.65]);
        assert_eq!(states[1].phis(), [0.0]);
        assert_eq!(states[1].sd(), None);
        assert_eq!(remark(&states[1]), "+0.00 · 1 of 3 seeds, 1 failed");
        let none = State {
            values: vec![],
            seeds: vec![(1.0, Seed::Missing)],
        };
        assert_eq!(none.mean(), None);
        assert_eq!(remark(&none), "none of 1 seeds finished");
        let broken = State {
            values: vec![],
            seeds: vec![(1.0, Seed::Failed), (2.0, Seed::Missing)],
        };
        assert_eq!(remark(&broken), "none of 2 seeds finished, 1 failed");
    }

    #[test]
    fn a_sweep_without_replicates_is_refused_with_its_axes() {
        let axes = vec!["rho_l".to_string(), "rho_s".to_string()];
        let e = replicate_axis(&axes, "fig2").unwrap_err().to_string();
        assert!(e.contains("needs a sweep with a replicate axis"), "{e}");
        assert!(e.contains("fig2 has the axes rho_l, rho_s"), "{e}");
        assert_eq!(replicate_axis(&["replicate".into()], "r").unwrap(), 0);
    }
}
