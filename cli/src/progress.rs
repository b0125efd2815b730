//! Progress on stderr: a redrawn bar with the time remaining on a terminal, plain lines
//! (every 10% or every minute) otherwise, nothing with `--quiet`.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    Bar,
    Lines,
    Quiet,
}

impl Style {
    pub fn detect(quiet: bool) -> Style {
        if quiet {
            Style::Quiet
        } else if std::io::stderr().is_terminal() {
            Style::Bar
        } else {
            Style::Lines
        }
    }
}

/// Reports `done / total` of some unit (steps, points) with an estimate of the time left.
#[derive(Debug)]
pub struct Progress {
    style: Style,
    label: String,
    start: Instant,
    last_draw: Option<Instant>,
    last_decile: u64,
}

impl Progress {
    pub fn new(style: Style, label: impl Into<String>) -> Progress {
        Progress {
            style,
            label: label.into(),
            start: Instant::now(),
            last_draw: None,
            last_decile: 0,
        }
    }

    /// End a bar drawn part way, so that what is printed next starts a line of its own.
    pub fn break_line(&mut self) {
        if self.style == Style::Bar && self.last_draw.is_some() {
            eprintln!();
        }
    }

    /// Update; `note` is appended to the line (e.g. the current Phi).
    pub fn update(&mut self, done: u64, total: u64, note: &str) {
        let now = Instant::now();
        let finished = done >= total;
        let fraction = if total == 0 {
            1.0
        } else {
            done as f64 / total as f64
        };
        match self.style {
            Style::Quiet => {}
            Style::Bar => {
                let due = self
                    .last_draw
                    .is_none_or(|t| now - t >= Duration::from_millis(200));
                if !(due || finished) {
                    return;
                }
                self.last_draw = Some(now);
                let width = 30;
                let filled = ((fraction * width as f64) as usize).min(width);
                let bar = format!("{}{}", "#".repeat(filled), "-".repeat(width - filled));
                eprint!(
                    "\r{} [{bar}] {:5.1}%  {} elapsed, {} left  {note}\x1b[K",
                    self.label,
                    100.0 * fraction,
                    clock(self.start.elapsed()),
                    self.remaining(fraction),
                );
                if finished {
                    eprintln!();
                }
                let _ = std::io::stderr().flush();
            }
            Style::Lines => {
                let decile = (fraction * 10.0).floor() as u64;
                let minute = self
                    .last_draw
                    .is_some_and(|t| now - t >= Duration::from_secs(60));
                if self.last_draw.is_some() && decile <= self.last_decile && !minute {
                    return;
                }
                self.last_draw = Some(now);
                self.last_decile = decile;
                eprintln!(
                    "{}: {:5.1}% ({done}/{total}), {} elapsed, {} left  {note}",
                    self.label,
                    100.0 * fraction,
                    clock(self.start.elapsed()),
                    self.remaining(fraction),
                );
            }
        }
    }

    fn remaining(&self, fraction: f64) -> String {
        if fraction <= 0.0 {
            return "?".into();
        }
        let elapsed = self.start.elapsed().as_secs_f64();
        clock(Duration::from_secs_f64(
            (elapsed / fraction - elapsed).max(0.0),
        ))
    }
}

/// 75 s -> "1m15s", 3725 s -> "1h02m05s".
pub fn clock(d: Duration) -> String {
    let s = d.as_secs();
    if s >= 3600 {
        format!("{}h{:02}m{:02}s", s / 3600, (s / 60) % 60, s % 60)
    } else if s >= 60 {
        format!("{}m{:02}s", s / 60, s % 60)
    } else {
        format!("{:.1}s", d.as_secs_f64())
    }
}
