//! Progress of a long run: the runner reports phases and samples to a [`Progress`]; the
//! terminal implementation draws an `indicatif` bar of simulated days and speed on stderr
//! and stays silent when stderr is not a terminal (logs, CI).

use std::io::IsTerminal;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Receives the runner's progress.
pub trait Progress {
    /// A phase (pre-control, or one controller's run) of `total_samples` samples begins.
    fn start(&mut self, label: &str, total_samples: u64, samples_per_day: u64);
    /// `samples` more samples are done.
    fn advance(&mut self, samples: u64);
    /// The phase ended (`ok` false when it failed).
    fn finish(&mut self, ok: bool);
}

/// Reports nothing (tests, library use).
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Progress for Silent {
    fn start(&mut self, _label: &str, _total_samples: u64, _samples_per_day: u64) {}
    fn advance(&mut self, _samples: u64) {}
    fn finish(&mut self, _ok: bool) {}
}

/// A progress bar per phase on stderr: simulated days done, simulated days per minute
/// of wall time and the remaining time; hidden when stderr is not a terminal.
#[derive(Debug)]
pub struct TerminalBar {
    visible: bool,
    bar: Option<ProgressBar>,
    samples_per_day: u64,
    total_days: f64,
    started: Instant,
}

impl Default for TerminalBar {
    fn default() -> Self {
        Self::new()
    }
}

impl TerminalBar {
    /// A bar that draws only if stderr is a terminal.
    pub fn new() -> Self {
        Self {
            visible: std::io::stderr().is_terminal(),
            bar: None,
            samples_per_day: 288,
            total_days: 0.0,
            started: Instant::now(),
        }
    }

    fn message(&self, done: u64) -> String {
        let days = done as f64 / self.samples_per_day.max(1) as f64;
        let minutes = self.started.elapsed().as_secs_f64() / 60.0;
        let speed = if minutes > 0.0 { days / minutes } else { 0.0 };
        format!("day {days:.1}/{:.0}, {speed:.1} d/min", self.total_days)
    }
}

impl Progress for TerminalBar {
    fn start(&mut self, label: &str, total_samples: u64, samples_per_day: u64) {
        self.finish(true);
        self.samples_per_day = samples_per_day.max(1);
        self.total_days = total_samples as f64 / self.samples_per_day as f64;
        self.started = Instant::now();
        let target = if self.visible {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        };
        let bar = ProgressBar::with_draw_target(Some(total_samples), target);
        let style = ProgressStyle::with_template("{prefix:>12} [{bar:25}] {msg}  eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> ");
        bar.set_style(style);
        bar.set_prefix(label.to_string());
        bar.set_message(self.message(0));
        self.bar = Some(bar);
    }

    fn advance(&mut self, samples: u64) {
        if let Some(bar) = &self.bar {
            bar.inc(samples);
            let done = bar.position();
            if done % 12 == 0 || Some(done) == bar.length() {
                bar.set_message(self.message(done));
            }
        }
    }

    fn finish(&mut self, ok: bool) {
        if let Some(bar) = self.bar.take() {
            let msg = self.message(bar.position());
            if ok {
                bar.finish_with_message(msg);
            } else {
                bar.abandon_with_message(format!("{msg}  FAILED"));
            }
        }
    }
}
