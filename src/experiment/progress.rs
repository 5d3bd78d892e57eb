//! Progress of a long run. The runner reports phases (the pre-control phase, then each
//! controller) and samples to a [`Progress`]. [`Console`] shows them to a person: a live
//! bar when stderr is a terminal, otherwise a plain line every so often (so a log file
//! fills while the run goes on). A worker process sends [`ProgressEvent`] lines to its
//! parent through [`EventSink`], and the parent shows one line per worker with
//! [`WorkerBoard`].

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::{Deserialize, Serialize};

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

/// Where a phase stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PhaseState {
    /// Samples are still being simulated.
    Running,
    /// Finished.
    Done,
    /// Stopped by an error.
    Failed,
}

/// The state of one phase at one instant: what a worker tells its parent, and what every
/// display formats with [`ProgressEvent::describe`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProgressEvent {
    /// The phase: the pre-control phase's name or the controller's.
    pub label: String,
    /// Samples done.
    pub done: u64,
    /// Samples in the phase.
    pub total: u64,
    /// Samples per simulated day (288 at 5 minutes).
    pub samples_per_day: u64,
    /// Wall time since the phase began, s.
    pub elapsed_s: f64,
    /// Running, done or failed.
    pub state: PhaseState,
}

impl ProgressEvent {
    /// The prefix that marks an event line among a worker's other output.
    pub const LINE_PREFIX: &'static str = "lbmpc-progress ";

    /// The event as one line (no newline) for [`ProgressEvent::from_line`].
    pub fn to_line(&self) -> String {
        // Serialising plain numbers and strings cannot fail.
        let json = serde_json::to_string(self).unwrap_or_default();
        format!("{}{json}", Self::LINE_PREFIX)
    }

    /// Reads a line written by [`ProgressEvent::to_line`]; `None` for any other line.
    pub fn from_line(line: &str) -> Option<Self> {
        serde_json::from_str(line.trim_end().strip_prefix(Self::LINE_PREFIX)?).ok()
    }

    /// Simulated days done.
    pub fn days_done(&self) -> f64 {
        self.done as f64 / self.samples_per_day.max(1) as f64
    }

    /// Simulated days in the phase.
    pub fn days_total(&self) -> f64 {
        self.total as f64 / self.samples_per_day.max(1) as f64
    }

    /// Simulated days per wall-clock minute so far (0 before the first sample).
    pub fn days_per_min(&self) -> f64 {
        if self.elapsed_s > 0.0 {
            self.days_done() / (self.elapsed_s / 60.0)
        } else {
            0.0
        }
    }

    /// Remaining wall time at the rate so far (`None` before the first sample).
    pub fn eta(&self) -> Option<Duration> {
        if self.done == 0 || self.elapsed_s <= 0.0 {
            return None;
        }
        let left = self.total.saturating_sub(self.done) as f64;
        Some(Duration::from_secs_f64(
            left * self.elapsed_s / self.done as f64,
        ))
    }

    /// "day 2.3/7, sample 662/2016, 1.20 d/min, eta 3m54s" (or "done in …", "FAILED at …").
    pub fn describe(&self) -> String {
        let head = format!(
            "day {:.1}/{:.0}, sample {}/{}",
            self.days_done(),
            self.days_total(),
            self.done,
            self.total
        );
        let took = clock(Duration::from_secs_f64(self.elapsed_s.max(0.0)));
        match self.state {
            PhaseState::Running => {
                let eta = self.eta().map_or_else(|| "?".to_string(), clock);
                format!("{head}, {:.2} d/min, eta {eta}", self.days_per_min())
            }
            PhaseState::Done => format!("{head}, done in {took}"),
            PhaseState::Failed => format!("{head}, FAILED after {took}"),
        }
    }
}

/// "1h02m", "3m54s" or "12s".
fn clock(d: Duration) -> String {
    let s = d.as_secs();
    match (s / 3600, (s / 60) % 60, s % 60) {
        (0, 0, sec) => format!("{sec}s"),
        (0, min, sec) => format!("{min}m{sec:02}s"),
        (h, min, _) => format!("{h}h{min:02}m"),
    }
}

/// The phase being tracked by a [`Progress`] implementation.
#[derive(Debug)]
struct Phase {
    label: String,
    done: u64,
    total: u64,
    samples_per_day: u64,
    started: Instant,
}

impl Phase {
    fn new(label: &str, total: u64, samples_per_day: u64) -> Self {
        Self {
            label: label.to_string(),
            done: 0,
            total,
            samples_per_day: samples_per_day.max(1),
            started: Instant::now(),
        }
    }

    fn event(&self, state: PhaseState) -> ProgressEvent {
        ProgressEvent {
            label: self.label.clone(),
            done: self.done,
            total: self.total,
            samples_per_day: self.samples_per_day,
            elapsed_s: self.started.elapsed().as_secs_f64(),
            state,
        }
    }
}

/// Progress for a person on stderr: an `indicatif` bar per phase when stderr is a
/// terminal, otherwise one plain line at each phase's start and end and every `every`
/// in between (a log then shows that the run is alive, and how fast it goes).
#[derive(Debug)]
pub struct Console {
    bar: Option<ProgressBar>,
    terminal: bool,
    every: Duration,
    phase: Option<Phase>,
    last_line: Instant,
}

impl Default for Console {
    fn default() -> Self {
        Self::new()
    }
}

impl Console {
    /// Plain lines every 30 s when stderr is not a terminal.
    pub const DEFAULT_EVERY: Duration = Duration::from_secs(30);

    /// A bar if stderr is a terminal, plain lines every [`Console::DEFAULT_EVERY`] if not.
    pub fn new() -> Self {
        Self {
            bar: None,
            terminal: std::io::stderr().is_terminal(),
            every: Self::DEFAULT_EVERY,
            phase: None,
            last_line: Instant::now(),
        }
    }

    /// The same display, with plain lines (if stderr is not a terminal) every `every`.
    pub fn every(mut self, every: Duration) -> Self {
        self.every = every;
        self
    }

    /// Plain lines every `every`, whatever stderr is.
    pub fn plain(every: Duration) -> Self {
        Self {
            terminal: false,
            every,
            ..Self::new()
        }
    }

    fn line(&mut self, state: PhaseState) {
        if let Some(p) = &self.phase {
            eprintln!("{:>14}: {}", p.label, p.event(state).describe());
            self.last_line = Instant::now();
        }
    }
}

impl Progress for Console {
    fn start(&mut self, label: &str, total_samples: u64, samples_per_day: u64) {
        self.finish(true);
        let phase = Phase::new(label, total_samples, samples_per_day);
        if self.terminal {
            let bar =
                ProgressBar::with_draw_target(Some(total_samples), ProgressDrawTarget::stderr());
            bar.set_style(bar_style());
            bar.set_prefix(label.to_string());
            bar.set_message(phase.event(PhaseState::Running).describe());
            self.bar = Some(bar);
            self.phase = Some(phase);
        } else {
            self.phase = Some(phase);
            self.line(PhaseState::Running);
        }
    }

    fn advance(&mut self, samples: u64) {
        let Some(p) = &mut self.phase else { return };
        p.done += samples;
        if let Some(bar) = &self.bar {
            bar.set_position(p.done);
            // The message (rate, ETA) once per simulated hour is plenty.
            if p.done % (p.samples_per_day / 24).max(1) == 0 {
                bar.set_message(p.event(PhaseState::Running).describe());
            }
        } else if self.last_line.elapsed() >= self.every {
            self.line(PhaseState::Running);
        }
    }

    fn finish(&mut self, ok: bool) {
        let state = if ok {
            PhaseState::Done
        } else {
            PhaseState::Failed
        };
        if let Some(bar) = self.bar.take() {
            let msg = self
                .phase
                .as_ref()
                .map(|p| p.event(state).describe())
                .unwrap_or_default();
            if ok {
                bar.finish_with_message(msg);
            } else {
                bar.abandon_with_message(msg);
            }
        } else if self.phase.is_some() {
            self.line(state);
        }
        self.phase = None;
    }
}

fn bar_style() -> ProgressStyle {
    ProgressStyle::with_template("{prefix:>14} [{bar:25}] {msg}")
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> ")
}

/// Sends [`ProgressEvent`] lines to `out` (a worker's stdout, read by its parent): at each
/// phase's start and end and at most every `every` in between.
#[derive(Debug)]
pub struct EventSink<W: Write> {
    out: W,
    every: Duration,
    phase: Option<Phase>,
    last_event: Instant,
}

impl<W: Write> EventSink<W> {
    /// Events to `out`, at most one per `every` while a phase runs.
    pub fn new(out: W, every: Duration) -> Self {
        Self {
            out,
            every,
            phase: None,
            last_event: Instant::now(),
        }
    }

    fn send(&mut self, state: PhaseState) {
        if let Some(p) = &self.phase {
            // A parent that went away must not stop the run: write errors are dropped.
            let _ = writeln!(self.out, "{}", p.event(state).to_line());
            let _ = self.out.flush();
            self.last_event = Instant::now();
        }
    }

    /// Gives the writer back.
    pub fn into_inner(self) -> W {
        self.out
    }
}

impl<W: Write> Progress for EventSink<W> {
    fn start(&mut self, label: &str, total_samples: u64, samples_per_day: u64) {
        self.finish(true);
        self.phase = Some(Phase::new(label, total_samples, samples_per_day));
        self.send(PhaseState::Running);
    }

    fn advance(&mut self, samples: u64) {
        let Some(p) = &mut self.phase else { return };
        p.done += samples;
        if self.last_event.elapsed() >= self.every {
            self.send(PhaseState::Running);
        }
    }

    fn finish(&mut self, ok: bool) {
        if self.phase.is_some() {
            self.send(if ok {
                PhaseState::Done
            } else {
                PhaseState::Failed
            });
        }
        self.phase = None;
    }
}

/// Both progress receivers get every call (a worker: its log and its parent).
#[derive(Debug)]
pub struct Tee<A, B>(pub A, pub B);

impl<A: Progress, B: Progress> Progress for Tee<A, B> {
    fn start(&mut self, label: &str, total_samples: u64, samples_per_day: u64) {
        self.0.start(label, total_samples, samples_per_day);
        self.1.start(label, total_samples, samples_per_day);
    }

    fn advance(&mut self, samples: u64) {
        self.0.advance(samples);
        self.1.advance(samples);
    }

    fn finish(&mut self, ok: bool) {
        self.0.finish(ok);
        self.1.finish(ok);
    }
}

/// One worker's row on a [`WorkerBoard`].
#[derive(Debug)]
struct WorkerRow {
    name: String,
    phases: usize,
    phase: usize,
    last: Option<ProgressEvent>,
    exited: Option<bool>,
    /// The plain line after the exit was written: an exited worker's line is not repeated.
    exit_shown: bool,
    bar: Option<ProgressBar>,
}

impl WorkerRow {
    /// "worker 1 (exmpc) 2/2 exmpc: day 2.3/7, …"
    fn describe(&self) -> String {
        let what = match (&self.last, self.exited) {
            (_, Some(false)) => "exited with an error; see its log".to_string(),
            (Some(e), _) => format!(
                "{}/{} {}: {}",
                self.phase,
                self.phases,
                e.label,
                e.describe()
            ),
            (None, Some(true)) => "finished".to_string(),
            (None, None) => "starting".to_string(),
        };
        format!("{}: {what}", self.name)
    }
}

/// The parent's view of its workers: one live bar per worker in a terminal, otherwise a
/// block of plain lines (one per worker) every `every` and whenever a phase ends.
#[derive(Debug)]
pub struct WorkerBoard<W: Write> {
    rows: Vec<WorkerRow>,
    plain: Option<W>,
    every: Duration,
    last_lines: Instant,
    // Kept alive so the bars stay drawn.
    _multi: Option<MultiProgress>,
}

impl WorkerBoard<std::io::Stderr> {
    /// On stderr: bars if it is a terminal, plain lines every `every` if not. `workers`
    /// holds each worker's name and its number of phases.
    pub fn stderr(workers: &[(String, usize)], every: Duration) -> Self {
        if std::io::stderr().is_terminal() {
            let multi = MultiProgress::with_draw_target(ProgressDrawTarget::stderr());
            // One width for every name, so the bars line up.
            let width = workers
                .iter()
                .map(|(n, _)| n.chars().count())
                .max()
                .unwrap_or(0);
            let style = ProgressStyle::with_template("{prefix} [{bar:25}] {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> ");
            let rows = workers
                .iter()
                .map(|(name, phases)| {
                    let bar = multi.add(ProgressBar::new(1));
                    bar.set_style(style.clone());
                    bar.set_prefix(format!("{name:<width$}"));
                    bar.set_message("starting");
                    WorkerRow {
                        name: name.clone(),
                        phases: *phases,
                        phase: 0,
                        last: None,
                        exited: None,
                        exit_shown: false,
                        bar: Some(bar),
                    }
                })
                .collect();
            Self {
                rows,
                plain: None,
                every,
                last_lines: Instant::now(),
                _multi: Some(multi),
            }
        } else {
            Self::plain(std::io::stderr(), workers, every)
        }
    }
}

impl<W: Write> WorkerBoard<W> {
    /// Plain lines to `out` (tests, logs).
    pub fn plain(out: W, workers: &[(String, usize)], every: Duration) -> Self {
        Self {
            rows: workers
                .iter()
                .map(|(name, phases)| WorkerRow {
                    name: name.clone(),
                    phases: *phases,
                    phase: 0,
                    last: None,
                    exited: None,
                    exit_shown: false,
                    bar: None,
                })
                .collect(),
            plain: Some(out),
            every,
            last_lines: Instant::now(),
            _multi: None,
        }
    }

    /// Worker `i` sent `event`.
    pub fn update(&mut self, i: usize, event: ProgressEvent) {
        let Some(row) = self.rows.get_mut(i) else {
            return;
        };
        if row.last.as_ref().is_none_or(|l| l.label != event.label) {
            row.phase += 1;
        }
        let ended = event.state != PhaseState::Running;
        if let Some(bar) = &row.bar {
            bar.set_length(event.total.max(1));
            bar.set_position(event.done);
            bar.set_message(format!(
                "{}/{} {}: {}",
                row.phase,
                row.phases,
                event.label,
                event.describe()
            ));
        }
        row.last = Some(event);
        if ended {
            self.lines();
        } else {
            self.tick();
        }
    }

    /// Worker `i` exited (`ok`: with success).
    pub fn exited(&mut self, i: usize, ok: bool) {
        if let Some(row) = self.rows.get_mut(i) {
            row.exited = Some(ok);
            if let Some(bar) = &row.bar {
                if ok {
                    bar.finish();
                } else {
                    bar.abandon_with_message("exited with an error; see its log");
                }
            }
        }
        self.lines();
    }

    /// Writes the plain lines if `every` has passed since the last ones.
    pub fn tick(&mut self) {
        if self.last_lines.elapsed() >= self.every {
            self.lines();
        }
    }

    /// Writes one plain line per worker now (nothing in terminal mode: the bars are live),
    /// except for workers that exited and whose last line was already written.
    pub fn lines(&mut self) {
        if let Some(out) = &mut self.plain {
            for row in self.rows.iter_mut().filter(|r| !r.exit_shown) {
                let _ = writeln!(out, "{}", row.describe());
                row.exit_shown = row.exited.is_some();
            }
            let _ = out.flush();
        }
        self.last_lines = Instant::now();
    }

    /// The plain writer back (tests).
    pub fn into_plain(self) -> Option<W> {
        self.plain
    }
}
