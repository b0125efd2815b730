//! The grids a sweep runs: the paper's ([`Preset`]), products of axes (`--vary`) and lists
//! of points (`--point`); each point's key, derived seed and setup; and the grid as
//! `sweep.json` records it ([`Manifest`]).

use clap::ValueEnum;
use serde::{Deserialize, Serialize};
use shaketray_kernel::hash::Fnv1a;
use shaketray_kernel::rng::SplitMix64;

use crate::failure::Failure;
use crate::setup::{Setup, AXES};

/// The paper's grids.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Preset {
    /// Fig. 1: the four typical states (a) (0.10, 0.65), (b) (0.30, 0.55), (c) (0.30, 0.25),
    /// (d) (0.40, 0.40), final states saved.
    Fig1,
    /// Fig. 2: rho_L, rho_S in 0.05..0.80 step 0.05 with rho_L + rho_S <= 0.85 (136 points).
    Fig2,
    /// Fig. 3: mu_L x mu_S in 0.01..10, 13 values a quarter-decade apart, at (0.25, 0.30).
    Fig3,
    /// Fig. 6: 1D, N_L = 2..20 x N_S = 0..32 step 2 (points whose block does not fit are
    /// reported as such).
    Fig6,
}

/// A grid: named axes and the points (one value per axis) in grid order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridSpec {
    pub name: String,
    pub axes: Vec<String>,
    pub points: Vec<Vec<f64>>,
    pub save_states: bool,
}

/// `sweep.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: String,
    pub grid: String,
    pub axes: Vec<AxisValues>,
    pub base: Setup,
    pub save_states: bool,
    /// Point keys in grid order, and their values (one per axis).
    pub points: Vec<String>,
    pub point_values: Vec<Vec<f64>>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AxisValues {
    pub name: String,
    pub values: Vec<f64>,
}

pub const MANIFEST_FORMAT: &str = "shaketray-sweep/1";

/// Values of an axis: `a,b,c`, `start:stop:step` or `log:start:stop:count`.
pub fn parse_values(spec: &str) -> Result<Vec<f64>, Failure> {
    let bad = |why: &str| {
        Failure::Usage(format!(
            "bad axis values '{spec}': {why} (use a,b,c | start:stop:step | log:start:stop:count)"
        ))
    };
    let num = |s: &str| {
        s.trim()
            .parse::<f64>()
            .map_err(|_| bad(&format!("'{s}' is not a number")))
    };
    let parts: Vec<&str> = spec.split(':').collect();
    let values = match parts.as_slice() {
        ["log", a, b, n] => {
            let (a, b) = (num(a)?, num(b)?);
            let n: usize = n
                .trim()
                .parse()
                .map_err(|_| bad("count must be a whole number"))?;
            if !(a > 0.0 && b > 0.0) || n < 2 {
                return Err(bad("a log range needs positive ends and at least 2 values"));
            }
            (0..n)
                .map(|i| {
                    10f64.powf(a.log10() + (b.log10() - a.log10()) * i as f64 / (n - 1) as f64)
                })
                .collect()
        }
        [a, b, step] => {
            let (a, b, step) = (num(a)?, num(b)?, num(step)?);
            if step.is_nan() || step <= 0.0 || b < a {
                return Err(bad("a range needs start <= stop and a positive step"));
            }
            let n = ((b - a) / step + 1e-9).floor() as usize + 1;
            if n > 100_000 {
                return Err(bad("more than 100000 values"));
            }
            (0..n).map(|i| a + step * i as f64).collect()
        }
        [_] => spec.split(',').map(num).collect::<Result<Vec<_>, _>>()?,
        _ => return Err(bad("unrecognised form")),
    };
    if values.iter().any(|v: &f64| !v.is_finite()) {
        return Err(bad("values must be finite"));
    }
    Ok(values.into_iter().map(clean).collect())
}

/// Round to 10 significant digits so that 0.05 * 3 is 0.15 and keys read naturally.
fn clean(v: f64) -> f64 {
    format!("{v:.9e}").parse().unwrap_or(v)
}

pub fn parse_axis(s: &str) -> Result<(String, Vec<f64>), Failure> {
    let (name, values) = s
        .split_once('=')
        .ok_or_else(|| Failure::Usage(format!("--vary '{s}': expected NAME=VALUES")))?;
    let name = name.trim().to_string();
    if !AXES.contains(&name.as_str()) {
        return Err(Failure::Usage(format!(
            "unknown sweep axis '{name}'; axes: {}",
            AXES.join(", ")
        )));
    }
    Ok((name, parse_values(values)?))
}

pub fn product(axes: &[(String, Vec<f64>)], max_rho_sum: Option<f64>) -> Vec<Vec<f64>> {
    let mut points: Vec<Vec<f64>> = vec![vec![]];
    for (_, values) in axes {
        points = points
            .into_iter()
            .flat_map(|p| {
                values.iter().map(move |v| {
                    let mut q = p.clone();
                    q.push(*v);
                    q
                })
            })
            .collect();
    }
    if let Some(max) = max_rho_sum {
        let il = axes.iter().position(|(n, _)| n == "rho_l");
        let is = axes.iter().position(|(n, _)| n == "rho_s");
        if let (Some(il), Some(is)) = (il, is) {
            points.retain(|p| p[il] + p[is] <= max + 1e-9);
        }
    }
    points
}

/// The paper's grid `preset`, with the base setup it implies (dimension, densities).
pub fn preset(preset: Preset, base: &mut Setup) -> GridSpec {
    let range = |a: f64, b: f64, s: f64| parse_values(&format!("{a}:{b}:{s}")).expect("preset");
    let axes_spec = |axes: Vec<(String, Vec<f64>)>, max: Option<f64>, name: &str| GridSpec {
        name: name.into(),
        axes: axes.iter().map(|a| a.0.clone()).collect(),
        points: product(&axes, max),
        save_states: false,
    };
    match preset {
        Preset::Fig1 => {
            let mut g = explicit(
                "fig1",
                &[
                    "rho_l=0.1,rho_s=0.65",
                    "rho_l=0.3,rho_s=0.55",
                    "rho_l=0.3,rho_s=0.25",
                    "rho_l=0.4,rho_s=0.4",
                ],
            )
            .expect("preset");
            g.save_states = true;
            g
        }
        Preset::Fig2 => {
            let v = range(0.05, 0.80, 0.05);
            axes_spec(
                vec![("rho_l".into(), v.clone()), ("rho_s".into(), v)],
                Some(0.85),
                "fig2",
            )
        }
        Preset::Fig3 => {
            base.rho_l = Some(0.25);
            base.rho_s = Some(0.30);
            let v = parse_values("log:0.01:10:13").expect("preset");
            axes_spec(
                vec![("mu_l".into(), v.clone()), ("mu_s".into(), v)],
                None,
                "fig3",
            )
        }
        Preset::Fig6 => axes_spec(
            vec![
                ("n_l".into(), range(2.0, 20.0, 1.0)),
                ("n_s".into(), range(0.0, 32.0, 2.0)),
            ],
            None,
            "fig6",
        ),
    }
}

/// A grid from an explicit list of points `NAME=V,NAME=V`.
pub fn explicit(name: &str, points: &[impl AsRef<str>]) -> Result<GridSpec, Failure> {
    let mut axes: Option<Vec<String>> = None;
    let mut out = Vec::new();
    for p in points {
        let p = p.as_ref();
        let mut names = Vec::new();
        let mut values = Vec::new();
        for pair in p.split(',') {
            let (n, v) = pair
                .split_once('=')
                .ok_or_else(|| Failure::Usage(format!("--point '{p}': expected NAME=V,NAME=V")))?;
            let n = n.trim().to_string();
            if !AXES.contains(&n.as_str()) {
                return Err(Failure::Usage(format!(
                    "unknown sweep axis '{n}'; axes: {}",
                    AXES.join(", ")
                )));
            }
            let v: f64 = v
                .trim()
                .parse()
                .map_err(|_| Failure::Usage(format!("--point '{p}': '{v}' is not a number")))?;
            names.push(n);
            values.push(clean(v));
        }
        match &axes {
            None => axes = Some(names),
            Some(a) if *a == names => {}
            Some(a) => {
                return Err(Failure::Usage(format!(
                    "every --point must name the same axes in the same order ({})",
                    a.join(",")
                )))
            }
        }
        out.push(values);
    }
    Ok(GridSpec {
        name: name.into(),
        axes: axes.unwrap_or_default(),
        points: out,
        save_states: false,
    })
}

/// The file-name key of a point: `rho_l=0.25_rho_s=0.3`.
pub fn point_key(axes: &[String], values: &[f64]) -> String {
    axes.iter()
        .zip(values)
        .map(|(n, v)| format!("{n}={v}"))
        .collect::<Vec<_>>()
        .join("_")
}

/// The seed of a point: SplitMix64 of FNV-1a over "shaketray-sweep-seed/1|<base>|<key>".
pub fn derived_seed(base_seed: u64, key: &str) -> u64 {
    let mut h = Fnv1a::new();
    h.bytes(format!("shaketray-sweep-seed/1|{base_seed}|{key}").as_bytes());
    SplitMix64::new(h.finish()).next_u64()
}

/// The setup of point `values` on `base`.
pub fn point_setup(
    spec: &GridSpec,
    base: &Setup,
    values: &[f64],
) -> Result<(String, Setup), Failure> {
    let key = point_key(&spec.axes, values);
    let mut s = base.clone();
    for (n, v) in spec.axes.iter().zip(values) {
        s.set(n, *v)?;
    }
    if s.tau > s.t_end {
        s.tau = s.t_end / 2.0;
    }
    s.seed = derived_seed(base.seed, &key);
    Ok((key, s))
}

pub fn manifest_of(spec: &GridSpec, base: &Setup) -> Manifest {
    Manifest {
        format: MANIFEST_FORMAT.into(),
        grid: spec.name.clone(),
        axes: spec
            .axes
            .iter()
            .enumerate()
            .map(|(i, n)| {
                let mut values: Vec<f64> = Vec::new();
                for p in &spec.points {
                    if !values.contains(&p[i]) {
                        values.push(p[i]);
                    }
                }
                AxisValues {
                    name: n.clone(),
                    values,
                }
            })
            .collect(),
        base: base.clone(),
        save_states: spec.save_states,
        points: spec
            .points
            .iter()
            .map(|p| point_key(&spec.axes, p))
            .collect(),
        point_values: spec.points.clone(),
    }
}

pub fn spec_of(m: &Manifest) -> GridSpec {
    GridSpec {
        name: m.grid.clone(),
        axes: m.axes.iter().map(|a| a.name.clone()).collect(),
        points: m.point_values.clone(),
        save_states: m.save_states,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_values_parse_to_clean_numbers() {
        let v = parse_values("0.05:0.8:0.05").unwrap();
        assert_eq!(v.len(), 16);
        assert_eq!(v[2], 0.15);
        assert_eq!(v[15], 0.8);
        let v = parse_values("log:0.01:10:13").unwrap();
        assert_eq!((v.len(), v[0], v[4], v[12]), (13, 0.01, 0.1, 10.0));
        assert_eq!(parse_values("1,2.5,4").unwrap(), vec![1.0, 2.5, 4.0]);
        assert!(parse_values("1:0:1").is_err());
        assert!(parse_values("log:0:1:3").is_err());
    }

    #[test]
    fn the_paper_grids_have_their_sizes() {
        let mut base = Setup::paper(2);
        assert_eq!(preset(Preset::Fig2, &mut base).points.len(), 136);
        assert_eq!(preset(Preset::Fig3, &mut base).points.len(), 169);
        assert_eq!((base.rho_l, base.rho_s), (Some(0.25), Some(0.30)));
        let mut base = Setup::paper(1);
        assert_eq!(preset(Preset::Fig6, &mut base).points.len(), 19 * 17);
        assert_eq!(preset(Preset::Fig1, &mut base).points.len(), 4);
    }

    #[test]
    fn derived_seeds_are_fixed_functions_of_the_point() {
        // Changing this changes every sweep's results: only with a new seed-format tag.
        assert_eq!(
            derived_seed(1, "rho_l=0.1_rho_s=0.1"),
            1_210_545_809_048_691_599
        );
        assert_ne!(
            derived_seed(2, "rho_l=0.1_rho_s=0.1"),
            derived_seed(1, "rho_l=0.1_rho_s=0.1")
        );
        assert_eq!(
            point_key(&["rho_l".into(), "rho_s".into()], &[0.25, 0.3]),
            "rho_l=0.25_rho_s=0.3"
        );
    }
}
