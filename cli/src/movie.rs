//! `run --movie` and `plot movie RUN`: the tray in the paper's style (the snapshot figure:
//! L grey, S black, to scale, the oscillation direction and a scale bar), one frame per
//! dump of the run's `dump.lammpstrj`, as `movie.gif` and, where `ffmpeg` is on the PATH,
//! `movie.mp4` (H.264, made from the GIF).
//!
//! The snapshot figures are drawn in greys only, so each frame maps exactly onto a fixed
//! palette of the 256 greys (no quantisation). Each frame after the first is stored as the
//! rectangle in which it differs from the one before (the rest is kept).

use std::borrow::Cow;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::events::Particle;
use crate::failure::Failure;
use crate::files::{remove_if_present, write_atomic};
use crate::plot::Figure;
use crate::setup::Setup;
use crate::snapshots::snapshot_of;

pub const GIF: &str = "movie.gif";
pub const MP4: &str = "movie.mp4";

/// Frames per second of the movies.
pub const FPS: u16 = 10;

fn gif_err(e: gif::EncodingError) -> Failure {
    Failure::Io(format!("writing the GIF: {e}"))
}

/// Grey level of an RGB pixel (exact for the greys the figures are drawn in).
fn grey(px: &[u8]) -> u8 {
    ((u32::from(px[0]) * 299 + u32::from(px[1]) * 587 + u32::from(px[2]) * 114 + 500) / 1000) as u8
}

/// The rectangle (left, top, width, height) in which two frames differ, if they do.
fn changed(a: &[u8], b: &[u8], w: usize, h: usize) -> Option<(usize, usize, usize, usize)> {
    let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
    for y in 0..h {
        let (ra, rb) = (&a[y * w..(y + 1) * w], &b[y * w..(y + 1) * w]);
        if ra == rb {
            continue;
        }
        let first = ra.iter().zip(rb).position(|(p, q)| p != q).unwrap_or(0);
        let last = w
            - 1
            - ra.iter()
                .rev()
                .zip(rb.iter().rev())
                .position(|(p, q)| p != q)
                .unwrap_or(0);
        x0 = x0.min(first);
        x1 = x1.max(last);
        y0 = y0.min(y);
        y1 = y;
    }
    (x0 <= x1).then(|| (x0, y0, x1 - x0 + 1, y1 - y0 + 1))
}

/// Write `movie.gif` (and `movie.mp4` with ffmpeg) into `dir` from frames (time, particles);
/// returns the files written, relative to `dir`.
pub fn write(
    dir: &Path,
    setup: &Setup,
    frames: impl IntoIterator<Item = (f64, Vec<Particle>)>,
) -> Result<Vec<String>, Failure> {
    let mut encoder: Option<gif::Encoder<Vec<u8>>> = None;
    let mut previous: Vec<u8> = Vec::new();
    let mut count = 0;
    for (t, particles) in frames {
        let fig = Figure::Snapshot(snapshot_of(
            setup,
            &particles,
            format!("t = {} s", crate::style::fmt_t(t)),
        ));
        let (w, h) = fig.size();
        let indices: Vec<u8> = fig.rgb()?.chunks_exact(3).map(grey).collect();
        let enc = match &mut encoder {
            Some(e) => e,
            None => {
                let palette: Vec<u8> = (0..=255u8).flat_map(|g| [g, g, g]).collect();
                let mut e =
                    gif::Encoder::new(Vec::new(), w as u16, h as u16, &palette).map_err(gif_err)?;
                e.set_repeat(gif::Repeat::Infinite).map_err(gif_err)?;
                encoder.insert(e)
            }
        };
        let (w, h) = (w as usize, h as usize);
        let rect = if previous.is_empty() {
            Some((0, 0, w, h))
        } else {
            changed(&previous, &indices, w, h)
        };
        // An unchanged frame still takes its time: one pixel, redrawn as it was.
        let (x, y, fw, fh) = rect.unwrap_or((0, 0, 1, 1));
        let buffer: Vec<u8> = (y..y + fh)
            .flat_map(|r| indices[r * w + x..r * w + x + fw].iter().copied())
            .collect();
        enc.write_frame(&gif::Frame {
            delay: 100 / FPS,
            left: x as u16,
            top: y as u16,
            width: fw as u16,
            height: fh as u16,
            buffer: Cow::Owned(buffer),
            ..gif::Frame::default()
        })
        .map_err(gif_err)?;
        previous = indices;
        count += 1;
    }
    let (Some(e), true) = (encoder, count > 0) else {
        return Err(Failure::Usage(format!(
            "no frames for a movie in {}",
            dir.display()
        )));
    };
    let out = e.into_inner().map_err(gif_err)?;
    let gif_path = dir.join(GIF);
    write_atomic(&gif_path, &out)?;
    let mut written = vec![GIF.to_string()];
    remove_if_present(&dir.join(MP4))?;
    match mp4(dir, &gif_path) {
        Ok(true) => written.push(MP4.to_string()),
        Ok(false) => eprintln!("ffmpeg is not on the PATH: {MP4} not written (the GIF is)"),
        Err(e) => eprintln!("{MP4} not written: {e}"),
    }
    Ok(written)
}

/// The movie of the run in `dir` (of `setup`), from its `dump.lammpstrj`.
pub fn from_dump(dir: &Path, setup: &Setup) -> Result<Vec<String>, Failure> {
    let path = dir.join(crate::dump::LAMMPS_FILE);
    if !path.is_file() {
        return Err(Failure::Usage(format!(
            "{} is missing: a movie is made from the LAMMPS dump of a run with --dump lammps \
             (or --movie)",
            path.display()
        )));
    }
    let states = crate::lammps::read_dump_frames(&path)?;
    let mut frames = Vec::with_capacity(states.len());
    for state in &states {
        let (_, particles) = crate::lammps::particles(
            &path,
            state,
            setup.dimension,
            [setup.d_l, setup.d_s],
            [setup.m_l, setup.m_s],
        )?;
        frames.push((state.step as f64 * setup.dt, particles));
    }
    write(dir, setup, frames)
}

/// `movie.mp4` from the GIF with ffmpeg; Ok(false) when there is no ffmpeg.
fn mp4(dir: &Path, gif_path: &Path) -> Result<bool, String> {
    let ffmpeg = std::env::var_os("SHAKETRAY_FFMPEG").unwrap_or_else(|| "ffmpeg".into());
    if Command::new(&ffmpeg).arg("-version").output().is_err() {
        return Ok(false);
    }
    let tmp: PathBuf = dir.join(format!(".{MP4}.tmp-{}.mp4", std::process::id()));
    let result = Command::new(&ffmpeg)
        .args(["-y", "-loglevel", "error", "-i"])
        .arg(gif_path)
        .args([
            "-movflags",
            "+faststart",
            "-pix_fmt",
            "yuv420p",
            "-vf",
            "scale=trunc(iw/2)*2:trunc(ih/2)*2",
        ])
        .arg(&tmp)
        .output()
        .map_err(|e| format!("ffmpeg: {e}"))?;
    if !result.status.success() {
        let _ = std::fs::remove_file(&tmp);
        return Err(format!(
            "ffmpeg failed: {}",
            String::from_utf8_lossy(&result.stderr).trim()
        ));
    }
    std::fs::rename(&tmp, dir.join(MP4))
        .map_err(|e| format!("{}: {e}", dir.join(MP4).display()))?;
    Ok(true)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_changed_rectangle_is_tight() {
        let w = 5;
        let a = vec![0u8; 20];
        let mut b = a.clone();
        b[w + 1] = 9;
        b[2 * w + 3] = 9;
        assert_eq!(super::changed(&a, &b, w, 4), Some((1, 1, 3, 2)));
        assert_eq!(super::changed(&a, &a, w, 4), None);
        assert_eq!(super::grey(&[150, 150, 150]), 150);
    }
}
