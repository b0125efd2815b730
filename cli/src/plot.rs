//! Figures: snapshots in the paper's style, heat maps with colour bars, Phi(t) curves with
//! snapshot panels. Every figure is drawn by one routine onto any plotters backend, and
//! saved as PNG (bitmap backend + the `png` encoder) and/or SVG.
//!
//! The heat maps are drawn in [`crate::heat_map`], the seed scatter in [`crate::scatter`];
//! the font, greys and number formats every figure shares are in [`crate::style`].

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use shaketray_kernel::Species;

use crate::events::Particle;
use crate::failure::Failure;
use crate::files::write_atomic;
use crate::heat_map::{draw_heat_map, HeatMap};
use crate::scatter::{draw_strips, Strips};
use crate::style::{fmt_num, font, plot_err, GREY};

/// Output formats of a figure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Png,
    Svg,
}

/// A particle configuration to draw.
#[derive(Clone, Debug)]
pub struct Snapshot {
    pub particles: Vec<Particle>,
    pub dimension: u8,
    pub w: f64,
    pub d_l: f64,
    pub d_s: f64,
    pub title: String,
}

#[derive(Clone, Debug)]
pub struct Curve {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

#[derive(Clone, Debug)]
pub struct Series {
    pub title: String,
    pub y_label: String,
    pub curves: Vec<Curve>,
    pub y_range: Option<(f64, f64)>,
    /// Snapshot panels under the curve; their times are marked on it.
    pub snapshots: Vec<(f64, Snapshot)>,
}

#[derive(Clone, Debug)]
pub enum Figure {
    Snapshot(Snapshot),
    /// Labelled snapshots on a grid of `columns` (Fig. 1).
    Panels {
        title: String,
        panels: Vec<Snapshot>,
        columns: usize,
    },
    HeatMap(HeatMap),
    Series(Series),
    /// Rows of dots (the seeds of a replicate sweep).
    Strips(Strips),
}

impl Figure {
    pub fn size(&self) -> (u32, u32) {
        match self {
            Figure::Snapshot(s) if s.dimension == 1 => (900, 210),
            Figure::Snapshot(_) => (560, 640),
            Figure::Panels {
                panels, columns, ..
            } => {
                let rows = panels.len().div_ceil(*columns).max(1) as u32;
                (440 * *columns as u32, 510 * rows + 40)
            }
            Figure::HeatMap(_) => (780, 640),
            Figure::Strips(s) => s.size(),
            Figure::Series(s) if s.snapshots.is_empty() => (820, 480),
            // 1D snapshots are strips, one under the other.
            Figure::Series(s) if s.snapshots[0].1.dimension == 1 => {
                (900, 440 + 200 * s.snapshots.len() as u32)
            }
            // The curve, then square panels 260 px wide with their title and footer.
            Figure::Series(s) => (260 * s.snapshots.len().max(3) as u32, 330 + 232 + 104),
        }
    }

    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), Failure> {
        area.fill(&WHITE).map_err(plot_err)?;
        match self {
            Figure::Snapshot(s) => draw_snapshot(area, s),
            Figure::Panels {
                title,
                panels,
                columns,
            } => {
                let (top, rest) = area.split_vertically(40);
                top.draw_text(
                    title,
                    &font(20.0).pos(Pos::new(HPos::Center, VPos::Center)),
                    (top.dim_in_pixel().0 as i32 / 2, 20),
                )
                .map_err(plot_err)?;
                let rows = panels.len().div_ceil(*columns).max(1);
                for (panel, sub) in panels.iter().zip(rest.split_evenly((rows, *columns))) {
                    draw_snapshot(&sub, panel)?;
                }
                Ok(())
            }
            Figure::HeatMap(h) => draw_heat_map(area, h),
            Figure::Series(s) => draw_series(area, s),
            Figure::Strips(s) => draw_strips(area, s),
        }
    }

    /// Save as `base.png` and/or `base.svg`; returns the files written.
    pub fn save(&self, base: &Path, formats: &[Format]) -> Result<Vec<PathBuf>, Failure> {
        let (w, h) = self.size();
        let mut written = Vec::new();
        for format in formats {
            let ext = match format {
                Format::Png => "png",
                Format::Svg => "svg",
            };
            // Append (a base like "t0030.0" has no extension to replace); drop one the
            // user gave.
            let stem = match base.extension().and_then(|e| e.to_str()) {
                Some("png" | "svg") => base.with_extension(""),
                _ => base.to_path_buf(),
            };
            let mut name = stem.file_name().unwrap_or_default().to_os_string();
            name.push(format!(".{ext}"));
            let path = stem.with_file_name(name);
            let bytes = match format {
                Format::Png => encode_png(&self.rgb()?, w, h)?,
                Format::Svg => {
                    let mut svg = String::new();
                    {
                        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
                        self.draw(&root)?;
                        root.present().map_err(plot_err)?;
                    }
                    svg.into_bytes()
                }
            };
            write_atomic(&path, &bytes)?;
            written.push(path);
        }
        Ok(written)
    }
}

impl Figure {
    /// The figure as 8-bit RGB pixels, row by row, of [`Figure::size`].
    pub fn rgb(&self) -> Result<Vec<u8>, Failure> {
        let (w, h) = self.size();
        let mut rgb = vec![0u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
            self.draw(&root)?;
            root.present().map_err(plot_err)?;
        }
        Ok(rgb)
    }
}

pub fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, Failure> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::High);
        let mut writer = enc.write_header().map_err(plot_err)?;
        writer.write_image_data(rgb).map_err(plot_err)?;
    }
    Ok(out)
}

/// A snapshot: the tray (periodic: particles across an edge are drawn on both sides),
/// L grey and S black to scale, the oscillation direction and a scale bar beneath.
fn draw_snapshot<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    s: &Snapshot,
) -> Result<(), Failure> {
    let (aw, ah) = area.dim_in_pixel();
    let (aw, ah) = (aw as f64, ah as f64);
    let title_h = 34.0;
    let foot_h = 56.0;
    // Wide enough that the periodic copies of edge particles, which reach up to one
    // diameter past the tray, stay inside this area (neighbouring panels are not masked).
    let margin = (s.d_l.max(s.d_s) * (aw - 28.0) / s.w + 3.0).max(14.0);
    let tray_w;
    let tray_h;
    if s.dimension == 1 {
        tray_w = aw - 2.0 * margin;
        tray_h = (tray_w / s.w * s.d_l * 2.2).max(20.0);
    } else {
        tray_w = (aw - 2.0 * margin).min(ah - title_h - foot_h - margin);
        tray_h = tray_w;
    }
    let x0 = (aw - tray_w) / 2.0;
    let y0 = title_h;
    let px = tray_w / s.w;
    let centre = |x: f64, y: f64| -> (i32, i32) {
        let yy = if s.dimension == 1 {
            y0 + tray_h / 2.0
        } else {
            // y up, as in a plot.
            y0 + tray_h - y * px
        };
        ((x0 + x * px).round() as i32, yy.round() as i32)
    };
    // L under S so that small particles in the gaps stay visible.
    for species in [Species::Large, Species::Small] {
        let (d, colour) = match species {
            Species::Large => (s.d_l, GREY),
            Species::Small => (s.d_s, BLACK),
        };
        let r = (d / 2.0 * px).max(1.0);
        for p in s.particles.iter().filter(|p| p.species == species) {
            let [x, y] = p.pos;
            let shifts = |v: f64| {
                let mut out = vec![0.0];
                if v < d / 2.0 {
                    out.push(s.w);
                }
                if v > s.w - d / 2.0 {
                    out.push(-s.w);
                }
                out
            };
            let ys = if s.dimension == 1 {
                vec![0.0]
            } else {
                shifts(y)
            };
            for dx in shifts(x) {
                for &dy in &ys {
                    area.draw(&Circle::new(centre(x + dx, y + dy), r, colour.filled()))
                        .map_err(plot_err)?;
                }
            }
        }
    }
    // Mask what spills over the tray's edges, then frame it.
    let (ix0, iy0) = (x0.round() as i32, y0.round() as i32);
    let (ix1, iy1) = ((x0 + tray_w).round() as i32, (y0 + tray_h).round() as i32);
    let (w_px, h_px) = (aw as i32, ah as i32);
    for rect in [
        [(0, 0), (w_px, iy0)],
        [(0, iy1), (w_px, h_px)],
        [(0, iy0), (ix0, iy1)],
        [(ix1, iy0), (w_px, iy1)],
    ] {
        area.draw(&Rectangle::new(rect, WHITE.filled()))
            .map_err(plot_err)?;
    }
    area.draw_text(
        &s.title,
        &font(17.0).pos(Pos::new(HPos::Center, VPos::Center)),
        ((aw / 2.0) as i32, (title_h / 2.0) as i32),
    )
    .map_err(plot_err)?;
    area.draw(&Rectangle::new(
        [(ix0, iy0), (ix1, iy1)],
        BLACK.stroke_width(1),
    ))
    .map_err(plot_err)?;
    // Footer: the oscillation direction (along x) and a scale bar.
    let fy = iy1 + 22;
    let arrow = |a: (i32, i32), b: (i32, i32)| PathElement::new(vec![a, b], BLACK.stroke_width(2));
    let (ax0, ax1) = (ix0 + 4, ix0 + 60);
    area.draw(&arrow((ax0, fy), (ax1, fy))).map_err(plot_err)?;
    for (tip, dir) in [(ax0, 1), (ax1, -1)] {
        area.draw(&arrow((tip, fy), (tip + 8 * dir, fy - 5)))
            .map_err(plot_err)?;
        area.draw(&arrow((tip, fy), (tip + 8 * dir, fy + 5)))
            .map_err(plot_err)?;
    }
    area.draw_text(
        "oscillation",
        &font(14.0).pos(Pos::new(HPos::Left, VPos::Top)),
        (ax0, fy + 8),
    )
    .map_err(plot_err)?;
    let bar_cm = scale_bar_length(s.w);
    let bar_px = (bar_cm * px).round() as i32;
    area.draw(&PathElement::new(
        vec![(ix1 - bar_px, fy), (ix1, fy)],
        BLACK.stroke_width(4),
    ))
    .map_err(plot_err)?;
    area.draw_text(
        &format!("{} cm", fmt_num(bar_cm)),
        &font(14.0).pos(Pos::new(HPos::Center, VPos::Top)),
        (ix1 - bar_px / 2, fy + 6),
    )
    .map_err(plot_err)?;
    Ok(())
}

/// The paper's 20 cm bar on its 40 cm tray; half the tray (a round number) elsewhere.
fn scale_bar_length(w: f64) -> f64 {
    if w >= 30.0 {
        20.0
    } else {
        let half = w / 2.0;
        let p = 10f64.powf(half.log10().floor());
        (half / p).floor() * p
    }
}

fn draw_series<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    s: &Series,
) -> Result<(), Failure> {
    let (top, bottom) = if s.snapshots.is_empty() {
        (area.clone(), None)
    } else {
        let h = area.dim_in_pixel().1;
        let top_h = if s.snapshots[0].1.dimension == 1 {
            440
        } else {
            330.min(h / 2)
        };
        let (t, b) = area.split_vertically(top_h);
        (t, Some(b))
    };
    let t_max = s
        .curves
        .iter()
        .flat_map(|c| c.points.iter().map(|p| p.0))
        .fold(0.0f64, f64::max)
        .max(1e-9);
    let (y_lo, y_hi) = s.y_range.unwrap_or_else(|| {
        let (lo, hi) = s
            .curves
            .iter()
            .flat_map(|c| c.points.iter().map(|p| p.1))
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        if lo.is_finite() && hi > lo {
            let pad = 0.05 * (hi - lo);
            (lo - pad, hi + pad)
        } else {
            (-1.0, 1.0)
        }
    });
    let mut chart = ChartBuilder::on(&top)
        .caption(&s.title, font(19.0))
        .margin(14)
        .x_label_area_size(48)
        .y_label_area_size(62)
        .build_cartesian_2d(0.0..t_max, y_lo..y_hi)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .light_line_style(RGBColor(235, 235, 235))
        .x_desc("t (s)")
        .y_desc(&s.y_label)
        .label_style(font(13.0))
        .axis_desc_style(font(16.0))
        .draw()
        .map_err(plot_err)?;
    let palette = [
        BLACK,
        RGBColor(200, 60, 40),
        RGBColor(40, 90, 200),
        RGBColor(40, 150, 60),
    ];
    for (k, c) in s.curves.iter().enumerate() {
        let col = palette[k % palette.len()];
        let series = chart
            .draw_series(LineSeries::new(
                c.points.iter().copied(),
                col.stroke_width(2),
            ))
            .map_err(plot_err)?;
        if s.curves.len() > 1 {
            series.label(c.label.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2))
            });
        }
    }
    for (t, _) in &s.snapshots {
        chart
            .draw_series(DashedLineSeries::new(
                vec![(*t, y_lo), (*t, y_hi)],
                6,
                4,
                RGBColor(120, 120, 120).stroke_width(1),
            ))
            .map_err(plot_err)?;
    }
    if s.curves.len() > 1 {
        chart
            .configure_series_labels()
            .label_font(font(13.0))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .map_err(plot_err)?;
    }
    if let Some(bottom) = bottom {
        let n = s.snapshots.len();
        let panels = if s.snapshots[0].1.dimension == 1 {
            bottom.split_evenly((n, 1))
        } else {
            bottom.split_evenly((1, n))
        };
        for ((_, snap), sub) in s.snapshots.iter().zip(panels) {
            draw_snapshot(&sub, snap)?;
        }
    }
    Ok(())
}
