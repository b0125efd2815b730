//! Heat maps of a sweep: one cell per grid point on the viridis scale, the value printed
//! in the cell where it fits, a colour bar, grey cells for points that did not fit or
//! failed, and outlined regions (the paper's Fig. 2).

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::failure::Failure;
use crate::style::{fmt_num, font, plot_err, EMPTY};

/// One axis of a heat map: grid values in order, drawn one cell each.
#[derive(Clone, Debug)]
pub struct Axis {
    pub label: String,
    pub values: Vec<f64>,
    /// Geometric spacing (shown on a log axis).
    pub log: bool,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cell {
    Value(f64),
    /// The 1D block state does not fit on the line.
    DoesNotFit,
    /// The kernel refused or stopped the run.
    Failed,
}

#[derive(Clone, Debug)]
pub struct HeatMap {
    pub title: String,
    pub x: Axis,
    pub y: Axis,
    /// (x index, y index, cell); absent cells are drawn empty.
    pub cells: Vec<(usize, usize, Cell)>,
    pub value_label: String,
    pub range: (f64, f64),
    /// Colour-bar value drawn as a line (x_ave^L = 1), if any.
    pub mark: Option<f64>,
    pub note: String,
    /// Regions drawn as outlines over the cells (the paper's Fig. 2 regions).
    pub outlines: Vec<Outline>,
}

/// A set of cells outlined on a heat map, labelled in its corner and in a legend.
#[derive(Clone, Debug)]
pub struct Outline {
    /// Short, in the region's corner ("(a)").
    pub label: String,
    /// A line of the legend ("(a) no stripes, Φ ≈ 0").
    pub legend: String,
    pub colour: (u8, u8, u8),
    /// (x index, y index) of the cells inside.
    pub cells: Vec<(usize, usize)>,
}

fn colour(v: f64, (lo, hi): (f64, f64)) -> RGBColor {
    let f = ((v - lo) / (hi - lo)).clamp(0.0, 1.0);
    ViridisRGB::get_color(f)
}

pub fn draw_heat_map<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    h: &HeatMap,
) -> Result<(), Failure> {
    let (aw, _) = area.dim_in_pixel();
    let (main, side) = area.split_horizontally(aw - 130);
    let (nx, ny) = (h.x.values.len() as i32, h.y.values.len() as i32);
    let axis_desc = |a: &Axis| {
        if a.log {
            format!("{} (log scale)", a.label)
        } else {
            a.label.clone()
        }
    };
    let mut chart = ChartBuilder::on(&main)
        .caption(&h.title, font(19.0))
        .margin(12)
        .margin_bottom(30)
        .x_label_area_size(56)
        .y_label_area_size(70)
        // An i32 range includes its end: 0..n-1 has the n cells (plus the segmented end).
        .build_cartesian_2d(
            (0..(nx - 1).max(0)).into_segmented(),
            (0..(ny - 1).max(0)).into_segmented(),
        )
        .map_err(plot_err)?;
    let label_of = |values: &[f64], v: &SegmentValue<i32>| match v {
        SegmentValue::CenterOf(i) | SegmentValue::Exact(i) => values
            .get(*i as usize)
            .map(|x| fmt_num(*x))
            .unwrap_or_default(),
        SegmentValue::Last => String::new(),
    };
    let xs = h.x.values.clone();
    let ys = h.y.values.clone();
    let x_fmt = move |v: &SegmentValue<i32>| label_of(&xs, v);
    let y_fmt = move |v: &SegmentValue<i32>| label_of(&ys, v);
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(nx as usize + 1)
        .y_labels(ny as usize + 1)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .x_desc(axis_desc(&h.x))
        .y_desc(axis_desc(&h.y))
        .label_style(font(13.0))
        .axis_desc_style(font(17.0))
        .draw()
        .map_err(plot_err)?;
    let cell_px = {
        let (xr, yr) = chart.plotting_area().get_pixel_range();
        (
            (xr.end - xr.start) / nx.max(1),
            (yr.end - yr.start) / ny.max(1),
        )
    };
    let rect = |i: usize, j: usize| {
        [
            (SegmentValue::Exact(i as i32), SegmentValue::Exact(j as i32)),
            (
                SegmentValue::Exact(i as i32 + 1),
                SegmentValue::Exact(j as i32 + 1),
            ),
        ]
    };
    for &(i, j, cell) in &h.cells {
        let fill = match cell {
            Cell::Value(v) => colour(v, h.range),
            Cell::DoesNotFit | Cell::Failed => EMPTY,
        };
        chart
            .draw_series(std::iter::once(Rectangle::new(rect(i, j), fill.filled())))
            .map_err(plot_err)?;
        let text = match cell {
            Cell::Value(v) if cell_px.0 >= 34 && cell_px.1 >= 16 => fmt_cell(v),
            Cell::Failed => "err".into(),
            _ => String::new(),
        };
        if !text.is_empty() {
            let dark = match cell {
                Cell::Value(v) => (v - h.range.0) / (h.range.1 - h.range.0) < 0.55,
                _ => false,
            };
            let size = (cell_px.1 as f64 * 0.45).clamp(9.0, 14.0);
            let style = font(size)
                .color(if dark { &WHITE } else { &BLACK })
                .pos(Pos::new(HPos::Center, VPos::Center));
            // `main` starts at the backend's origin, so backend coordinates are its own.
            let at = chart.backend_coord(&(
                SegmentValue::CenterOf(i as i32),
                SegmentValue::CenterOf(j as i32),
            ));
            main.draw_text(&text, &style, at).map_err(plot_err)?;
        }
    }
    // Each outline is the cell sides between a cell inside and one outside, drawn a few
    // pixels inside the region (more for each later region), so that regions sharing a
    // side stay apart.
    for (k, o) in h.outlines.iter().enumerate() {
        let colour = RGBColor(o.colour.0, o.colour.1, o.colour.2);
        let inset = 2 + 3 * k as i32;
        let inside =
            |i: i64, j: i64| i >= 0 && j >= 0 && o.cells.contains(&(i as usize, j as usize));
        let corner = |i: usize, j: usize| {
            chart.backend_coord(&(SegmentValue::Exact(i as i32), SegmentValue::Exact(j as i32)))
        };
        // How far a side's end moves along the side: back at a convex corner (the other
        // side there is drawn too), on at a concave one (the diagonal cell is inside).
        let end_shift = |perpendicular_inside: bool, diagonal_inside: bool| {
            if !perpendicular_inside {
                -inset
            } else if diagonal_inside {
                inset
            } else {
                0
            }
        };
        for &(i, j) in &o.cells {
            let (ii, jj) = (i as i64, j as i64);
            // (x0, y0) is the cell's bottom left in pixels, (x1, y1) its top right (y grows
            // downwards).
            let ((x0, y0), (x1, y1)) = (corner(i, j), corner(i + 1, j + 1));
            for dx in [-1i64, 1] {
                if !inside(ii + dx, jj) {
                    let x = if dx < 0 { x0 + inset } else { x1 - inset };
                    let bottom = end_shift(inside(ii, jj - 1), inside(ii + dx, jj - 1));
                    let top = end_shift(inside(ii, jj + 1), inside(ii + dx, jj + 1));
                    let line = PathElement::new(
                        vec![(x, y0 + bottom), (x, y1 - top)],
                        colour.stroke_width(2),
                    );
                    main.draw(&line).map_err(plot_err)?;
                }
            }
            for dy in [-1i64, 1] {
                if !inside(ii, jj + dy) {
                    let y = if dy < 0 { y0 - inset } else { y1 + inset };
                    let left = end_shift(inside(ii - 1, jj), inside(ii - 1, jj + dy));
                    let right = end_shift(inside(ii + 1, jj), inside(ii + 1, jj + dy));
                    let line = PathElement::new(
                        vec![(x0 - left, y), (x1 + right, y)],
                        colour.stroke_width(2),
                    );
                    main.draw(&line).map_err(plot_err)?;
                }
            }
        }
        // The label in the top left corner of the region's top left cell.
        if let Some(&(i, j)) = o.cells.iter().min_by_key(|&&(i, j)| (i, usize::MAX - j)) {
            let (x, y) = corner(i, j + 1);
            let style = font(13.0)
                .color(&colour)
                .pos(Pos::new(HPos::Left, VPos::Top));
            main.draw_text(&o.label, &style, (x + inset + 2, y + inset + 1))
                .map_err(plot_err)?;
        }
    }
    if !h.outlines.is_empty() {
        // The legend in the plot's top right corner (the empty corner of the Fig. 2 grid).
        let (xr, yr) = chart.plotting_area().get_pixel_range();
        let x = xr.end - 200;
        for (k, o) in h.outlines.iter().enumerate() {
            let colour = RGBColor(o.colour.0, o.colour.1, o.colour.2);
            let style = font(13.0)
                .color(&colour)
                .pos(Pos::new(HPos::Left, VPos::Top));
            main.draw_text(&o.legend, &style, (x, yr.start + 6 + 18 * k as i32))
                .map_err(plot_err)?;
        }
        let style = font(12.0).pos(Pos::new(HPos::Left, VPos::Top));
        main.draw_text(
            "the paper's regions",
            &style,
            (x, yr.start + 10 + 18 * h.outlines.len() as i32),
        )
        .map_err(plot_err)?;
    }
    if !h.note.is_empty() {
        main.draw_text(
            &h.note,
            &font(12.0).pos(Pos::new(HPos::Left, VPos::Bottom)),
            (8, main.dim_in_pixel().1 as i32 - 4),
        )
        .map_err(plot_err)?;
    }
    draw_colour_bar(&side, h)
}

fn fmt_cell(v: f64) -> String {
    if v.abs() >= 100.0 {
        format!("{v:.0}")
    } else if v.abs() >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

fn draw_colour_bar<DB: DrawingBackend>(
    side: &DrawingArea<DB, Shift>,
    h: &HeatMap,
) -> Result<(), Failure> {
    let (lo, hi) = h.range;
    let mut bar = ChartBuilder::on(side)
        .margin_top(40)
        .margin_bottom(98)
        .margin_right(40)
        .y_label_area_size(48)
        .caption(&h.value_label, font(17.0))
        .set_label_area_size(LabelAreaPosition::Top, 14)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(plot_err)?;
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(6)
        .y_label_formatter(&|v| fmt_cell(*v))
        .label_style(font(13.0))
        .draw()
        .map_err(plot_err)?;
    let steps = 200;
    bar.draw_series((0..steps).map(|k| {
        let a = lo + (hi - lo) * k as f64 / steps as f64;
        let b = lo + (hi - lo) * (k + 1) as f64 / steps as f64;
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            colour(0.5 * (a + b), h.range).filled(),
        )
    }))
    .map_err(plot_err)?;
    if let Some(m) = h.mark {
        if m > lo && m < hi {
            bar.draw_series(std::iter::once(PathElement::new(
                vec![(0.0, m), (1.0, m)],
                RED.stroke_width(2),
            )))
            .map_err(plot_err)?;
        }
    }
    bar.draw_series(std::iter::once(Rectangle::new(
        [(0.0, lo), (1.0, hi)],
        BLACK.stroke_width(1),
    )))
    .map_err(plot_err)?;
    Ok(())
}
