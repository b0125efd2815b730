//! Strip plots: one row per state, a dot for each value (the seeds of a replicate sweep),
//! a bar at their mean, faint bands at expected values, coloured tags in the row labels
//! and a remark beside each row.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::failure::Failure;
use crate::style::{fmt_num, font, plot_err, text_width};

/// A strip plot over a horizontal value axis.
#[derive(Clone, Debug)]
pub struct Strips {
    pub title: String,
    pub value_label: String,
    pub range: (f64, f64),
    /// From the top down.
    pub rows: Vec<Strip>,
    pub note: String,
    /// The legend's words for the bands ("the paper's Φ_av in the region"); none without.
    pub band_legend: String,
}

#[derive(Clone, Debug)]
pub struct Strip {
    pub label: String,
    /// Short coloured words before the label (the region letters).
    pub tags: Vec<(String, (u8, u8, u8))>,
    /// One dot each, in order (spread a little vertically so that equal values show).
    pub values: Vec<f64>,
    pub mean: Option<f64>,
    /// Faint bands at these values.
    pub bands: Vec<(f64, (u8, u8, u8))>,
    /// Beside the row, right of the axis.
    pub remark: String,
    /// A line separates rows of different groups.
    pub group: usize,
}

/// Pixel heights of the parts of a strip plot.
const ROW_H: u32 = 30;
const TITLE_H: u32 = 44;
const AXIS_H: u32 = 46;
const FOOT_H: u32 = 30;
const LABEL_PT: f64 = 14.0;
const REMARK_PT: f64 = 13.0;
const DOT: RGBColor = RGBColor(40, 90, 200);

impl Strips {
    /// 560 px of axis at least, beside the widest label and remark.
    pub fn size(&self) -> (u32, u32) {
        let rows = self.rows.len().max(1) as u32;
        let (left, right) = self.side_widths();
        let w = (left + right + 24 + 560).max(900) as u32;
        (w, TITLE_H + ROW_H * rows + AXIS_H + FOOT_H + 16)
    }

    /// The widths of the label area (tags, labels) and of the remark area, in pixels.
    fn side_widths(&self) -> (i32, i32) {
        let widest = |f: &dyn Fn(&Strip) -> i32| self.rows.iter().map(f).max().unwrap_or(0);
        let tags = widest(&|r| tags_width(&r.tags));
        let labels = widest(&|r| text_width(&r.label, LABEL_PT));
        let remarks = widest(&|r| text_width(&r.remark, REMARK_PT));
        (tags + labels + 24, remarks + 20)
    }
}

fn rgb((r, g, b): (u8, u8, u8)) -> RGBColor {
    RGBColor(r, g, b)
}

/// The width of a row's tags, drawn one after another with a space between.
fn tags_width(tags: &[(String, (u8, u8, u8))]) -> i32 {
    tags.iter().map(|(t, _)| text_width(t, LABEL_PT) + 4).sum()
}

pub fn draw_strips<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    s: &Strips,
) -> Result<(), Failure> {
    let n = s.rows.len().max(1);
    let (left_w, right_w) = s.side_widths();
    let (lo, hi) = s.range;
    let pad = 0.04 * (hi - lo);
    let (aw, ah) = area.dim_in_pixel();
    let (main, foot) = area.split_vertically(ah - FOOT_H);
    let mut chart = ChartBuilder::on(&main)
        .caption(&s.title, font(19.0))
        .margin(12)
        .x_label_area_size(AXIS_H)
        .y_label_area_size(left_w as u32)
        .right_y_label_area_size(right_w as u32)
        .build_cartesian_2d((lo - pad)..(hi + pad), 0.0..n as f64)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .disable_y_mesh()
        .y_labels(0)
        .x_labels(5)
        .x_label_formatter(&|v| fmt_num(*v))
        .max_light_lines(1)
        .light_line_style(RGBColor(240, 240, 240))
        .bold_line_style(RGBColor(225, 225, 225))
        .x_desc(&s.value_label)
        .label_style(font(13.0))
        .axis_desc_style(font(16.0))
        .draw()
        .map_err(plot_err)?;
    // Row k (from the top) is the band [n - k - 1, n - k] of the y axis.
    let centre = |k: usize| (n - k) as f64 - 0.5;
    if lo < 0.0 && 0.0 < hi {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(0.0, 0.0), (0.0, n as f64)],
                RGBColor(110, 110, 110).stroke_width(1),
            )))
            .map_err(plot_err)?;
    }
    let band_half = 0.02 * (hi - lo);
    for (k, row) in s.rows.iter().enumerate() {
        let y = centre(k);
        if k > 0 && s.rows[k - 1].group != row.group {
            let top = (n - k) as f64;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(lo - pad, top), (hi + pad, top)],
                    RGBColor(170, 170, 170).stroke_width(1),
                )))
                .map_err(plot_err)?;
        }
        for &(v, colour) in &row.bands {
            let c = rgb(colour);
            chart
                .draw_series([
                    Rectangle::new(
                        [(v - band_half, y - 0.42), (v + band_half, y + 0.42)],
                        c.mix(0.28).filled(),
                    ),
                    Rectangle::new(
                        [
                            (v - band_half * 0.15, y - 0.42),
                            (v + band_half * 0.15, y + 0.42),
                        ],
                        c.mix(0.8).filled(),
                    ),
                ])
                .map_err(plot_err)?;
        }
        let m = row.values.len();
        chart
            .draw_series(row.values.iter().enumerate().map(|(i, v)| {
                let dy = if m > 1 {
                    0.5 * (i as f64 / (m - 1) as f64 - 0.5)
                } else {
                    0.0
                };
                Circle::new((v.clamp(lo, hi), y + dy), 5, DOT.mix(0.7).filled())
            }))
            .map_err(plot_err)?;
        if let Some(mean) = row.mean {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(mean, y - 0.4), (mean, y + 0.4)],
                    BLACK.stroke_width(3),
                )))
                .map_err(plot_err)?;
        }
        // `main` starts at the backend's origin, so backend coordinates are its own.
        let (x0, yc) = chart.backend_coord(&(lo - pad, y));
        let (x1, _) = chart.backend_coord(&(hi + pad, y));
        main.draw_text(
            &row.label,
            &font(LABEL_PT).pos(Pos::new(HPos::Right, VPos::Center)),
            (x0 - 10, yc),
        )
        .map_err(plot_err)?;
        let mut tx = x0 - left_w + 8;
        for (tag, colour) in &row.tags {
            let colour = rgb(*colour);
            let style = font(LABEL_PT)
                .color(&colour)
                .pos(Pos::new(HPos::Left, VPos::Center));
            main.draw_text(tag, &style, (tx, yc)).map_err(plot_err)?;
            tx += text_width(tag, LABEL_PT) + 4;
        }
        main.draw_text(
            &row.remark,
            &font(REMARK_PT).pos(Pos::new(HPos::Left, VPos::Center)),
            (x1 + 10, yc),
        )
        .map_err(plot_err)?;
    }
    draw_footer(&foot, s, aw as i32)
}

/// The note on the left, the legend (dot, mean, band) on the right.
fn draw_footer<DB: DrawingBackend>(
    foot: &DrawingArea<DB, Shift>,
    s: &Strips,
    width: i32,
) -> Result<(), Failure> {
    let y = 12;
    let small = |anchor| font(12.0).pos(Pos::new(anchor, VPos::Center));
    foot.draw_text(&s.note, &small(HPos::Left), (12, y))
        .map_err(plot_err)?;
    let items: Vec<&str> = ["one seed", "their mean", s.band_legend.as_str()]
        .into_iter()
        .filter(|t| !t.is_empty())
        .collect();
    let widths: Vec<i32> = items.iter().map(|t| text_width(t, 12.0)).collect();
    // Each item is a 14 px symbol, 6 px, its words, 18 px.
    let total: i32 = widths.iter().map(|w| 14 + 6 + w + 18).sum();
    let mut x = width - 12 - total + 18;
    for (k, (text, w)) in items.iter().zip(&widths).enumerate() {
        match k {
            0 => foot.draw(&Circle::new((x + 7, y), 5, DOT.mix(0.7).filled())),
            1 => foot.draw(&PathElement::new(
                vec![(x + 7, y - 8), (x + 7, y + 8)],
                BLACK.stroke_width(3),
            )),
            _ => foot.draw(&Rectangle::new(
                [(x + 2, y - 8), (x + 12, y + 8)],
                RGBColor(120, 120, 120).mix(0.35).filled(),
            )),
        }
        .map_err(plot_err)?;
        foot.draw_text(text, &small(HPos::Left), (x + 20, y))
            .map_err(plot_err)?;
        x += 14 + 6 + w + 18;
    }
    Ok(())
}
