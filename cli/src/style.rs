//! What every figure shares: the shipped font (ab_glyph renders the DejaVu Sans subset in
//! `assets/`, so nothing depends on the machine's fonts), the greys, numbers as the labels
//! print them, and the error a failed drawing gives.

use std::sync::Once;

use plotters::prelude::*;

use crate::failure::Failure;

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans-subset.ttf");

pub const FAMILY: &str = "sans-serif";

/// The L particles' grey (the paper: "gray particles correspond to L-particles").
pub const GREY: RGBColor = RGBColor(150, 150, 150);

/// Cells with no value (a block that does not fit, a point not run yet).
pub const EMPTY: RGBColor = RGBColor(215, 215, 215);

fn fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        if plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_err() {
            panic!("the shipped font assets/DejaVuSans-subset.ttf is not a valid font");
        }
    });
}

pub fn font(size: f64) -> TextStyle<'static> {
    fonts();
    (FAMILY, size).into_font().color(&BLACK)
}

pub fn plot_err<E: std::fmt::Debug>(e: E) -> Failure {
    Failure::Io(format!("drawing failed: {e:?}"))
}

/// Shortest readable form of a grid value: 0.05, 0.3, 10, 1e-3.
pub fn fmt_num(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.0e}");
    }
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

/// A time in seconds, to the millisecond, as [`fmt_num`] prints numbers ("4", "7.25").
pub fn fmt_t(t: f64) -> String {
    fmt_num((t * 1000.0).round() / 1000.0)
}

/// The pixel width of a text in [`font`] of `size` (0 when no glyphs render), to size the
/// label areas that hold it.
pub fn text_width(text: &str, size: f64) -> i32 {
    font(size)
        .font
        .layout_box(text)
        .map_or(0, |((x0, _), (x1, _))| x1 - x0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_font_renders_text() {
        assert!(text_width("Phi_av ρ_L μ", 20.0) > 50);
    }

    #[test]
    fn grid_values_print_short() {
        assert_eq!(fmt_num(0.05), "0.05");
        assert_eq!(fmt_num(0.30000000000000004), "0.3");
        assert_eq!(fmt_num(10.0), "10");
        assert_eq!(fmt_num(0.0178), "0.0178");
    }
}
