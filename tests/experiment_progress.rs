//! Progress a person can see: the event lines a worker sends its parent, the parent's
//! per-worker lines, and a real two-worker `paper_comparison` run whose stderr (not a
//! terminal here) and worker logs fill while it runs.

mod bad_input_support;

use std::time::Duration;

use bad_input_support::{run_example, temp_dir};
use lbmpc::experiment::{EventSink, PhaseState, Progress, ProgressEvent, WorkerBoard};

fn event(done: u64, state: PhaseState) -> ProgressEvent {
    ProgressEvent {
        label: "exmpc".into(),
        done,
        total: 2016,
        samples_per_day: 288,
        elapsed_s: 120.0,
        state,
    }
}

#[test]
fn events_round_trip_and_describe_day_rate_and_eta() {
    let e = event(576, PhaseState::Running);
    let line = e.to_line();
    assert!(line.starts_with(ProgressEvent::LINE_PREFIX) && !line.contains('\n'));
    assert_eq!(
        ProgressEvent::from_line(&format!("{line}\n")),
        Some(e.clone())
    );
    for other in [
        "",
        "exmpc: day 1.0/7",
        "lbmpc-progress {not json",
        "lbmpc-progress {}",
    ] {
        assert_eq!(ProgressEvent::from_line(other), None, "{other}");
    }
    // 2 days in 2 minutes: 1 d/min, 5 days left: 5 minutes.
    assert_eq!(e.days_per_min(), 1.0);
    assert_eq!(e.eta(), Some(Duration::from_secs(300)));
    assert_eq!(
        e.describe(),
        "day 2.0/7, sample 576/2016, 1.00 d/min, eta 5m00s"
    );
    assert_eq!(event(0, PhaseState::Running).eta(), None);
    assert!(event(0, PhaseState::Running).describe().ends_with("eta ?"));
    assert!(event(2016, PhaseState::Done)
        .describe()
        .ends_with("done in 2m00s"));
    assert!(event(9, PhaseState::Failed)
        .describe()
        .contains("FAILED after 2m00s"));
}

#[test]
fn the_sink_sends_start_and_end_and_throttles_between() {
    let parse = |bytes: Vec<u8>| -> Vec<ProgressEvent> {
        String::from_utf8(bytes)
            .unwrap()
            .lines()
            .map(|l| ProgressEvent::from_line(l).expect("every line is an event"))
            .collect()
    };
    // Never due between start and end: exactly two events per phase.
    let mut slow = EventSink::new(Vec::new(), Duration::from_secs(3600));
    slow.start("identification", 10, 288);
    (0..10).for_each(|_| slow.advance(1));
    slow.finish(true);
    slow.start("lbmpc", 5, 288);
    slow.advance(2);
    slow.finish(false);
    let ev = parse(slow.into_inner());
    let summary: Vec<(&str, u64, PhaseState)> = ev
        .iter()
        .map(|e| (e.label.as_str(), e.done, e.state))
        .collect();
    assert_eq!(
        summary,
        vec![
            ("identification", 0, PhaseState::Running),
            ("identification", 10, PhaseState::Done),
            ("lbmpc", 0, PhaseState::Running),
            ("lbmpc", 2, PhaseState::Failed),
        ]
    );
    // Always due: one event per advance as well.
    let mut fast = EventSink::new(Vec::new(), Duration::ZERO);
    fast.start("rbc", 3, 288);
    (0..3).for_each(|_| fast.advance(1));
    fast.finish(true);
    let done: Vec<u64> = parse(fast.into_inner()).iter().map(|e| e.done).collect();
    assert_eq!(done, vec![0, 1, 2, 3, 3]);
}

#[test]
fn the_board_prints_one_line_per_worker_with_its_phase() {
    let workers = vec![
        ("worker 0 (exmpc)".to_string(), 2),
        ("worker 1 (lbmpc, rbc)".to_string(), 3),
    ];
    let mut board = WorkerBoard::plain(Vec::new(), &workers, Duration::from_secs(3600));
    board.lines();
    board.update(
        0,
        ProgressEvent {
            label: "identification".into(),
            ..event(288, PhaseState::Running)
        },
    );
    board.update(
        0,
        ProgressEvent {
            label: "identification".into(),
            ..event(2016, PhaseState::Done)
        },
    );
    board.update(0, event(576, PhaseState::Running));
    board.exited(1, false);
    let text = String::from_utf8(board.into_plain().unwrap()).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    // Three blocks of two lines: the first by hand, one at the phase's end, one at exit.
    assert_eq!(lines.len(), 6, "{text}");
    assert_eq!(lines[0], "worker 0 (exmpc): starting");
    assert_eq!(lines[1], "worker 1 (lbmpc, rbc): starting");
    assert!(
        lines[2].starts_with(
            "worker 0 (exmpc): 1/2 identification: day 7.0/7, sample 2016/2016, done in"
        ),
        "{}",
        lines[2]
    );
    assert!(
        lines[4].starts_with(
            "worker 0 (exmpc): 2/2 exmpc: day 2.0/7, sample 576/2016, 1.00 d/min, eta 5m00s"
        ),
        "{}",
        lines[4]
    );
    assert_eq!(
        lines[5],
        "worker 1 (lbmpc, rbc): exited with an error; see its log"
    );
}

#[test]
fn an_exited_worker_is_shown_once_and_not_repeated_while_the_other_runs() {
    let workers = vec![
        ("worker 0 (exmpc)".to_string(), 1),
        ("worker 1 (rbc)".to_string(), 1),
    ];
    let mut board = WorkerBoard::plain(Vec::new(), &workers, Duration::ZERO);
    board.update(1, event(2016, PhaseState::Done));
    board.exited(1, true);
    for done in [300, 600, 900] {
        board.update(0, event(done, PhaseState::Running));
    }
    let text = String::from_utf8(board.into_plain().unwrap()).unwrap();
    let rbc: Vec<&str> = text.lines().filter(|l| l.starts_with("worker 1")).collect();
    // At its phase's end, then once at its exit; not with each of worker 0's three ticks.
    assert_eq!(rbc.len(), 2, "{text}");
    assert!(rbc[1].contains("done in"), "{text}");
    let exmpc = text.lines().filter(|l| l.starts_with("worker 0")).count();
    assert_eq!(exmpc, 5, "{text}");
}

/// The default paper run's shape, small: two workers; the parent's stderr (a pipe) carries
/// periodic lines for each, and each worker's log holds its own lines.
#[test]
fn two_workers_report_progress_while_they_run() {
    let out = temp_dir("progress-workers");
    let run = run_example(
        "paper_comparison",
        &[
            "--controllers",
            "rbc,rbc-reset",
            "--id-days",
            "0",
            "--control-days",
            "2",
            "--jobs",
            "2",
            "--progress-every",
            "0.05",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    for (i, name) in [(0, "rbc"), (1, "rbc-reset")] {
        let prefix = format!("worker {i} ({name}): ");
        let mine: Vec<&str> = run
            .stderr
            .lines()
            .filter(|l| l.starts_with(&prefix))
            .collect();
        assert!(
            mine.iter().any(|l| l.contains("2/2 ")
                && l.contains(&format!("{name}: day 2.0/2, sample 576/576, done in"))),
            "no finished line for worker {i}:\n{}",
            run.stderr
        );
        assert!(
            mine.iter().any(|l| l.contains("1/2 ")),
            "no pre-control line:\n{}",
            run.stderr
        );
        let log = std::fs::read_to_string(out.join(format!(".worker-{i}.log"))).unwrap();
        assert!(
            log.lines().any(|l| l
                .trim_start()
                .starts_with(&format!("{name}: day 2.0/2, sample 576/576, done in"))),
            "worker {i}'s log:\n{log}"
        );
    }
    assert!(
        !run.stderr.contains(ProgressEvent::LINE_PREFIX),
        "raw events leaked:\n{}",
        run.stderr
    );
    let _ = std::fs::remove_dir_all(out);
}
