//! Figures of a sweep folder: `plot map`, heat maps of a two-axis sweep (the paper's Figs.
//! 2, 3, 6, with its Fig. 2 regions), and `plot states`, the final states of a sweep run
//! with `--save-states` side by side (Fig. 1).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};

use crate::failure::Failure;
use crate::files::read_json;
use crate::grid::{point_setup, spec_of, AxisValues, Manifest};
use crate::heat_map::{Axis, Cell, HeatMap, Outline};
use crate::plot::{Figure, Format};
use crate::point::{point_path, PointResult};
use crate::setup::axis_label;

/// What a heat map shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Value {
    /// Phi_av (2D)
    PhiAv,
    /// Phi at the end of the run (2D)
    PhiFinal,
    /// x_ave^L (1D)
    XAve,
    /// MSD of the L particles (1D)
    Msd,
}

#[derive(Args, Debug, Clone)]
pub struct MapArgs {
    /// Sweep folder
    pub sweep: PathBuf,
    /// Value to map [default: phi-av in 2D, x-ave in 1D]
    #[arg(long, value_enum)]
    pub value: Option<Value>,
    /// Colour range LO:HI [default: -1:1 for Phi; the data's range otherwise]
    #[arg(long)]
    pub range: Option<String>,
    /// Output file without extension [default: <sweep>/map_<value>]
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    #[arg(long, value_delimiter = ',', default_value = "png,svg")]
    pub format: Vec<Format>,
    /// Title [default: from the grid]
    #[arg(long)]
    pub title: Option<String>,
    /// Outline the paper's Fig. 2 regions (a)-(d) (MODEL.md section 7); needs the axes
    /// rho_l and rho_s
    #[arg(long)]
    pub regions: bool,
}

/// A region of the paper's Fig. 2 (MODEL.md section 7).
pub struct PaperRegion {
    /// "(a)".
    pub label: &'static str,
    /// What the paper reports there.
    pub paper: &'static str,
    /// The paper's Phi_av there (its "Phi_av ~ ...").
    pub expected: f64,
    /// Outline and label colour.
    pub colour: (u8, u8, u8),
    /// The test on (rho_L, rho_S).
    pub inside: fn(f64, f64) -> bool,
}

/// The paper's four regions of Fig. 2. scripts/regions.py states the same four, to
/// tabulate a sweep's results.csv against them.
pub const PAPER_REGIONS: [PaperRegion; 4] = {
    const E: f64 = 1e-9;
    [
        PaperRegion {
            label: "(a)",
            paper: "no stripes, Φ_av ≈ 0",
            expected: 0.0,
            colour: (255, 127, 14),
            inside: |l, s| l <= 0.1 + E || s <= 0.1 + E,
        },
        PaperRegion {
            label: "(b)",
            paper: "perpendicular, Φ_av ≈ -1",
            expected: -1.0,
            colour: (214, 39, 40),
            inside: |l, s| l >= 0.15 - E && s >= 0.45 - E,
        },
        PaperRegion {
            label: "(c)",
            paper: "parallel, Φ_av ≈ +1",
            expected: 1.0,
            colour: (227, 119, 194),
            inside: |l, s| {
                l + s <= 0.55 + E
                    && (0.15 - E..=0.40 + E).contains(&l)
                    && (0.15 - E..=0.35 + E).contains(&s)
            },
        },
        PaperRegion {
            label: "(d)",
            paper: "crossed, Φ_av ≈ 0",
            expected: 0.0,
            colour: (23, 190, 207),
            inside: |l, s| {
                (0.55 - E..=0.85 + E).contains(&(l + s)) && (0.20 - E..=0.40 + E).contains(&s)
            },
        },
    ]
};

/// The paper's regions that hold (rho_L, rho_S), in order ((c) and (d) share a diagonal).
pub fn regions_of(rho_l: f64, rho_s: f64) -> impl Iterator<Item = &'static PaperRegion> {
    PAPER_REGIONS
        .iter()
        .filter(move |r| (r.inside)(rho_l, rho_s))
}

/// The outlines of the paper's regions on a map with axes x = rho_l, y = rho_s: every grid
/// cell inside each (the grid's own points only: `--max-rho-sum` cells stay out).
fn paper_outlines(
    xa: &AxisValues,
    ya: &AxisValues,
    points: &[Vec<f64>],
    dims: (usize, usize),
) -> Result<Vec<Outline>, Failure> {
    if xa.name != "rho_l" || ya.name != "rho_s" {
        return Err(Failure::Usage(format!(
            "--regions needs a map of rho_s over rho_l; this one is {} over {}",
            ya.name, xa.name
        )));
    }
    Ok(PAPER_REGIONS
        .iter()
        .map(|r| {
            let mut cells: Vec<(usize, usize)> = points
                .iter()
                .filter(|p| (r.inside)(p[dims.0], p[dims.1]))
                .filter_map(|p| {
                    let i = xa.values.iter().position(|v| *v == p[dims.0])?;
                    let j = ya.values.iter().position(|v| *v == p[dims.1])?;
                    Some((i, j))
                })
                .collect();
            cells.sort_unstable();
            cells.dedup();
            Outline {
                label: r.label.to_string(),
                legend: format!("{} {}", r.label, r.paper),
                colour: r.colour,
                cells,
            }
        })
        .collect())
}

pub fn map_command(a: &MapArgs) -> Result<(), Failure> {
    let (fig, value) = map_figure(a)?;
    let name = match value {
        Value::PhiAv => "phi_av",
        Value::PhiFinal => "phi_final",
        Value::XAve => "x_ave",
        Value::Msd => "msd",
    };
    let base = a
        .out
        .clone()
        .unwrap_or_else(|| a.sweep.join(format!("map_{name}")));
    for p in fig.save(&base, &a.format)? {
        println!("{}", p.display());
    }
    Ok(())
}

fn is_geometric(v: &[f64]) -> bool {
    v.len() >= 3
        && v.iter().all(|x| *x > 0.0)
        && v.windows(2)
            .all(|w| ((w[1] / w[0]) / (v[1] / v[0]) - 1.0).abs() < 1e-6)
        && ((v[2] - v[1]) / (v[1] - v[0]) - 1.0).abs() > 1e-3
}

pub fn map_figure(a: &MapArgs) -> Result<(Figure, Value), Failure> {
    let m: Manifest = read_json(&a.sweep.join("sweep.json"))?;
    let dims: Vec<usize> = (0..m.axes.len())
        .filter(|&i| m.axes[i].name != "replicate" && m.axes[i].values.len() > 1)
        .collect();
    if dims.len() != 2 {
        return Err(Failure::Usage(format!(
            "a map needs a sweep with two axes of several values; {} has {}",
            a.sweep.display(),
            dims.len()
        )));
    }
    let value = a.value.unwrap_or(if m.base.dimension == 1 {
        Value::XAve
    } else {
        Value::PhiAv
    });
    let two_d = m.base.dimension == 2;
    if two_d != matches!(value, Value::PhiAv | Value::PhiFinal) {
        return Err(Failure::Usage(format!(
            "{value:?} is not measured in a {}D sweep",
            m.base.dimension
        )));
    }
    let (xa, ya) = (&m.axes[dims[0]], &m.axes[dims[1]]);
    // Mean over replicates (and any other axis of one value) per cell.
    let mut sums: BTreeMap<(usize, usize), (f64, usize, Option<Cell>)> = BTreeMap::new();
    let mut all = Vec::new();
    let spec = spec_of(&m);
    let mut present = 0;
    for (p, key) in spec.points.iter().zip(&m.points) {
        let Ok(r) = read_json::<PointResult>(&point_path(&a.sweep, key)) else {
            continue;
        };
        present += 1;
        let xi = xa.values.iter().position(|v| *v == p[dims[0]]).unwrap_or(0);
        let yi = ya.values.iter().position(|v| *v == p[dims[1]]).unwrap_or(0);
        let e = sums.entry((xi, yi)).or_insert((0.0, 0, None));
        let v = r.results.as_ref().and_then(|res| match value {
            Value::PhiAv => res.phi_av,
            Value::PhiFinal => res.phi_final,
            Value::XAve => res.x_ave_l,
            Value::Msd => res.msd,
        });
        match (r.status.as_str(), v) {
            ("ok", Some(v)) => {
                e.0 += v;
                e.1 += 1;
                all.push(v);
            }
            ("does_not_fit", _) => e.2 = Some(Cell::DoesNotFit),
            _ => e.2 = Some(Cell::Failed),
        }
    }
    let cells: Vec<(usize, usize, Cell)> = sums
        .into_iter()
        .map(|((i, j), (s, n, other))| {
            (
                i,
                j,
                if n > 0 {
                    Cell::Value(s / n as f64)
                } else {
                    other.unwrap_or(Cell::Failed)
                },
            )
        })
        .collect();
    let range = match &a.range {
        Some(r) => {
            let (lo, hi) = r
                .split_once(':')
                .and_then(|(l, h)| Some((l.parse::<f64>().ok()?, h.parse::<f64>().ok()?)))
                .filter(|(l, h)| l < h)
                .ok_or_else(|| {
                    Failure::Usage(format!("--range '{r}': expected LO:HI with LO < HI"))
                })?;
            (lo, hi)
        }
        None if two_d => (-1.0, 1.0),
        None => {
            let lo = all.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = all.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if lo.is_finite() && hi > lo {
                if value == Value::XAve {
                    (lo.min(0.9), hi.max(1.1))
                } else {
                    (lo.min(0.0), hi)
                }
            } else {
                (0.0, 1.0)
            }
        }
    };
    let value_label = match value {
        Value::PhiAv => "Φ_av",
        Value::PhiFinal => "Φ(T)",
        Value::XAve => "x_ave^L (cm)",
        Value::Msd => "MSD (cm²)",
    };
    let b = &m.base;
    let where_ = if two_d {
        let mut s = format!("W = {} cm, T = {} s", b.w, b.t_end);
        if !m.axes.iter().any(|a| a.name == "rho_l") {
            if let (Some(l), Some(r)) = (b.rho_l, b.rho_s) {
                s = format!("(ρ_L, ρ_S) = ({l}, {r}), {s}");
            }
        }
        s
    } else {
        format!("1D, W = {} cm, window [{}, {}] s", b.w, b.tau, b.t_end)
    };
    let title = a
        .title
        .clone()
        .unwrap_or_else(|| format!("{value_label}: {where_}"));
    let note = format!(
        "{present} of {} grid points run{}",
        m.points.len(),
        if two_d {
            ""
        } else {
            "; grey: the block state does not fit (N_L D_L + N_S D_S > W)"
        }
    );
    let outlines = if a.regions {
        paper_outlines(xa, ya, &spec.points, (dims[0], dims[1]))?
    } else {
        Vec::new()
    };
    let axis = |a: &AxisValues| Axis {
        label: axis_label(&a.name),
        values: a.values.clone(),
        log: is_geometric(&a.values),
    };
    Ok((
        Figure::HeatMap(HeatMap {
            title,
            x: axis(xa),
            y: axis(ya),
            cells,
            value_label: value_label.into(),
            range,
            mark: (value == Value::XAve).then_some(1.0),
            note,
            outlines,
        }),
        value,
    ))
}

#[derive(Args, Debug, Clone)]
pub struct StatesArgs {
    /// Sweep folder run with --save-states (e.g. --grid fig1)
    pub sweep: PathBuf,
    /// Panels per row
    #[arg(long, default_value_t = 2)]
    pub columns: usize,
    /// Output file without extension [default: <sweep>/states]
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    #[arg(long, value_delimiter = ',', default_value = "png,svg")]
    pub format: Vec<Format>,
}

pub fn states_command(a: &StatesArgs) -> Result<(), Failure> {
    if a.columns == 0 {
        return Err(Failure::Usage("--columns must be at least 1".into()));
    }
    let fig = states_figure(&a.sweep, a.columns)?;
    let base = a.out.clone().unwrap_or_else(|| a.sweep.join("states"));
    for p in fig.save(&base, &a.format)? {
        println!("{}", p.display());
    }
    Ok(())
}

/// The final states of a sweep's points side by side (Fig. 1 for `--grid fig1`).
pub fn states_figure(dir: &Path, columns: usize) -> Result<Figure, Failure> {
    let m: Manifest = read_json(&dir.join("sweep.json"))?;
    if !m.save_states {
        return Err(Failure::Usage(format!(
            "{} was run without --save-states: it has no final states to draw",
            dir.display()
        )));
    }
    let fig1 = m.grid.starts_with("fig1");
    let names = [
        "(a) no stripes",
        "(b) perpendicular stripes",
        "(c) parallel stripes",
        "(d) crossed stripes",
    ];
    let spec = spec_of(&m);
    let mut panels = Vec::new();
    for (i, pt) in spec.points.iter().enumerate() {
        let (key, setup) = point_setup(&spec, &m.base, pt)?;
        let path = dir.join("states").join(format!("{key}.csv"));
        if !path.exists() {
            continue;
        }
        let particles = crate::snapshots::read_snapshot_csv(&path)?;
        let values: Vec<String> = pt.iter().map(|v| crate::style::fmt_num(*v)).collect();
        let title = if fig1 {
            format!(
                "{} ({})",
                names.get(i).copied().unwrap_or(""),
                values.join(", ")
            )
        } else {
            key.replace('_', " ")
                .replace(" l=", "_l=")
                .replace(" s=", "_s=")
        };
        panels.push(crate::snapshots::snapshot_of(&setup, &particles, title));
    }
    if panels.is_empty() {
        return Err(Failure::Usage(format!(
            "{} has no finished states yet",
            dir.display()
        )));
    }
    let axes = if fig1 { "(ρ_L, ρ_S) " } else { "" };
    Ok(Figure::Panels {
        title: format!(
            "Final states {axes}at t = {} s, W = {} cm",
            m.base.t_end, m.base.w
        ),
        panels,
        columns,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::preset;
    use crate::grid::Preset;
    use crate::setup::Setup;

    #[test]
    fn paper_regions_cover_the_fig2_points_the_paper_names() {
        let mut base = Setup::paper(2);
        let spec = preset(Preset::Fig2, &mut base);
        let axis = |name: &str, k: usize| {
            let mut values: Vec<f64> = spec.points.iter().map(|p| p[k]).collect();
            values.sort_by(f64::total_cmp);
            values.dedup();
            AxisValues {
                name: name.into(),
                values,
            }
        };
        let (xa, ya) = (axis("rho_l", 0), axis("rho_s", 1));
        let outlines = paper_outlines(&xa, &ya, &spec.points, (0, 1)).unwrap();
        // Counted from MODEL.md section 7's inequalities over the 136 points.
        let counts: Vec<usize> = outlines.iter().map(|o| o.cells.len()).collect();
        assert_eq!(counts, [58, 21, 20, 35]);
        // The paper's (c) and (d) share the diagonal rho_L + rho_S = 0.55, where its default
        // case (0.30, 0.25) lies; inside, each point is in one region.
        let cell = |l: f64, s: f64| {
            let i = xa.values.iter().position(|v| (v - l).abs() < 1e-9).unwrap();
            let j = ya.values.iter().position(|v| (v - s).abs() < 1e-9).unwrap();
            (i, j)
        };
        let holding = |c| -> Vec<&str> {
            outlines
                .iter()
                .filter(|o| o.cells.contains(&c))
                .map(|o| o.label.as_str())
                .collect()
        };
        assert_eq!(holding(cell(0.30, 0.25)), ["(c)", "(d)"]);
        assert_eq!(holding(cell(0.25, 0.25)), ["(c)"]);
        assert_eq!(holding(cell(0.40, 0.40)), ["(d)"]);
        assert_eq!(holding(cell(0.30, 0.55)), ["(b)"]);
        assert_eq!(holding(cell(0.10, 0.65)), ["(a)"]);
        // On any other map the outlines are refused, not drawn in the wrong place.
        assert!(paper_outlines(&ya, &xa, &spec.points, (1, 0)).is_err());
    }
}
