//! Drives `examples/serve.rs` over pipes with the plant simulator as the building: one
//! request per sample from the plant's measurements (with `--faults moderate`, sensor and
//! valve faults on this side), the plant advanced with each reply's setpoints. With
//! `--kills K` it kills the service with SIGKILL at K seeded instants (half of them the
//! moment its state file's temporary copy appears, i.e. during the state write), restarts
//! it and resends the request that got no reply; the setpoints must equal those of an
//! uninterrupted run. It samples the service's resident set as it goes.
//!
//! ```text
//! cargo build --release --examples
//! target/release/examples/drive_service --out run-a --hours 24 --kills 20 -- --identify-samples 144
//! target/release/examples/drive_service --out run-b --hours 24 -- --identify-samples 144
//! cmp run-a/setpoints.csv run-b/setpoints.csv
//! ```
//!
//! Writes into `--out`: `setpoints.csv` (sample, t_s, T_cs, T_zs per zone, source),
//! `replies.jsonl` (each sample's reply as received), `kills.csv` (sample, phase, whether the
//! temporary file was present, the restart's outcome), `rss.csv` (the service's VmRSS) and
//! `serve.stderr`; `state.json` is the service's state file. Prints a summary.

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, ExitCode, Stdio};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use clap::Parser;
use lbmpc::building::Building;
use lbmpc::experiment::{FaultConfig, FaultInjector, MonthDay};
use lbmpc::plant::{Simulator, SimulatorConfig};
use lbmpc::site::Site;
use lbmpc::weather::Weather;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[derive(Parser, Debug)]
#[command(about = "Drives the serve example with the plant simulator, optionally killing it")]
struct Args {
    /// Output directory (created; its state file is removed first).
    #[arg(long, default_value = "service-run")]
    out: PathBuf,
    /// The serve binary (default: `serve` beside this one).
    #[arg(long, value_name = "PATH")]
    serve: Option<PathBuf>,
    /// Simulated hours.
    #[arg(long, default_value_t = 24.0)]
    hours: f64,
    /// First day (MM-DD), at 00:00.
    #[arg(long, default_value = "06-05", value_parser = parse_month_day)]
    start: MonthDay,
    /// Weather file, for the plant and passed to the service (default: embedded June).
    #[arg(long, value_name = "FILE.epw")]
    weather: Option<PathBuf>,
    /// Seed of the plant's noise.
    #[arg(long, default_value_t = 7)]
    plant_seed: u64,
    /// Sensor and valve faults on the driver's side.
    #[arg(long, default_value = "none", value_parser = ["none", "moderate"])]
    faults: String,
    /// SIGKILLs of the service, at seeded instants.
    #[arg(long, default_value_t = 0)]
    kills: usize,
    /// Seed of the kill instants.
    #[arg(long, default_value_t = 1)]
    kill_seed: u64,
    /// Samples between readings of the service's resident set.
    #[arg(long, default_value_t = 12)]
    rss_every: usize,
    /// Flags for the service (after `--`), e.g. `--identify-samples 144`.
    #[arg(last = true)]
    serve_args: Vec<String>,
}

fn parse_month_day(s: &str) -> Result<MonthDay, String> {
    s.parse::<MonthDay>().map_err(|e| e.to_string())
}

/// How a planned kill picks its instant.
#[derive(Debug, Clone, Copy)]
enum KillAt {
    /// When the temporary state file appears (the service is writing its state).
    StateWrite,
    /// This long after the request was sent.
    After(Duration),
}

/// A running service: its process, its stdin and a channel of its stdout lines.
struct Service {
    child: Child,
    stdin: ChildStdin,
    replies: Receiver<String>,
}

impl Service {
    fn spawn(serve: &Path, args: &[String], stderr: &Path) -> Result<Self, String> {
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(stderr)
            .map_err(|e| format!("{}: {e}", stderr.display()))?;
        let mut child = Command::new(serve)
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(log)
            .spawn()
            .map_err(|e| format!("starting {}: {e}", serve.display()))?;
        let stdin = child.stdin.take().ok_or("no stdin")?;
        let stdout = child.stdout.take().ok_or("no stdout")?;
        let (tx, replies) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Ok(Self {
            child,
            stdin,
            replies,
        })
    }

    fn send(&mut self, line: &str) -> bool {
        writeln!(self.stdin, "{line}")
            .and_then(|_| self.stdin.flush())
            .is_ok()
    }

    /// SIGKILL, then wait; returns a reply that made it out before the kill, if any.
    fn kill(mut self) -> Option<String> {
        let _ = self.child.kill();
        let _ = self.child.wait();
        drop(self.stdin);
        // The reader ends at EOF; whatever it read before is in the channel.
        self.replies.recv_timeout(Duration::from_secs(10)).ok()
    }

    fn rss_kib(&self) -> Option<u64> {
        let status = std::fs::read_to_string(format!("/proc/{}/status", self.child.id())).ok()?;
        status
            .lines()
            .find_map(|l| l.strip_prefix("VmRSS:"))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("drive_service: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: &Args) -> Result<(), String> {
    let serve = match &args.serve {
        Some(p) => p.clone(),
        None => std::env::current_exe()
            .map_err(|e| e.to_string())?
            .with_file_name(format!("serve{}", std::env::consts::EXE_SUFFIX)),
    };
    std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let state = args.out.join("state.json");
    let temp = lbmpc::atomic_write::temp_path(&state);
    for f in [&state, &temp] {
        let _ = std::fs::remove_file(f);
    }
    let stderr = args.out.join("serve.stderr");
    let _ = std::fs::remove_file(&stderr);
    let mut serve_args = vec!["--state".to_string(), state.display().to_string()];
    if let Some(w) = &args.weather {
        serve_args.extend(["--weather".to_string(), w.display().to_string()]);
    }
    serve_args.extend(args.serve_args.iter().cloned());

    let weather = match &args.weather {
        Some(p) => Weather::from_epw(p).map_err(|e| e.to_string())?,
        None => Weather::embedded_june_miami(),
    };
    let building = Building::office5();
    let n = building.n_zones();
    let env = Site::new(weather, building).map_err(|e| e.to_string())?;
    let t0 = args.start.t_s();
    let params = env.plant_params().clone();
    let mut sim = Simulator::new(
        params.clone(),
        SimulatorConfig {
            seed: args.plant_seed,
            ..SimulatorConfig::default()
        },
        params.initial_state(23.5),
        t0,
    )
    .map_err(|e| e.to_string())?;
    let fault_config = match args.faults.as_str() {
        "moderate" => FaultConfig::moderate(),
        _ => FaultConfig::default(),
    };
    let mut faults = FaultInjector::new(fault_config, args.plant_seed, n);
    let samples = (args.hours * 12.0).round() as usize;

    // The kills: distinct samples, seeded; every other one during the state write.
    let mut rng = ChaCha8Rng::seed_from_u64(args.kill_seed);
    let mut kill_at: Vec<Option<KillAt>> = vec![None; samples];
    let kills = args.kills.min(samples);
    let mut planned = 0;
    while planned < kills {
        let k = rng.random_range(0..samples);
        if kill_at[k].is_none() {
            kill_at[k] = Some(if planned % 2 == 0 {
                KillAt::StateWrite
            } else {
                // Up to 0.4 s: most of a step (MHE and MPC solves, the write).
                KillAt::After(Duration::from_micros(rng.random_range(0..400_000)))
            });
            planned += 1;
        }
    }

    let file = |name: &str| {
        let p = args.out.join(name);
        std::fs::File::create(&p).map_err(|e| format!("{}: {e}", p.display()))
    };
    let mut setpoints = std::io::BufWriter::new(file("setpoints.csv")?);
    let mut replies_out = std::io::BufWriter::new(file("replies.jsonl")?);
    let mut kills_out = file("kills.csv")?;
    let mut rss_out = file("rss.csv")?;
    let zs: Vec<String> = (1..=n).map(|i| format!("t_zs_{i}_c")).collect();
    writeln!(setpoints, "sample,t_s,t_cs_c,{},source", zs.join(",")).map_err(io)?;
    writeln!(kills_out, "sample,how,phase,temp_file_present,restart").map_err(io)?;
    writeln!(rss_out, "sample,day,rss_kib,wall_s").map_err(io)?;

    let clock = Instant::now();
    let mut service = Some(Service::spawn(&serve, &serve_args, &stderr)?);
    let mut restarts = 0;
    let mut in_write = 0;
    let mut m = sim.measure(&env).map_err(|e| e.to_string())?;
    for (k, planned_kill) in kill_at.iter().enumerate() {
        let y = faults.sensors(k, &m.measured);
        let request = serde_json::json!({
            "t_s": m.t_s,
            "t_zone_c": y.t_a_c.iter().map(|v| v.is_finite().then_some(*v)).collect::<Vec<_>>(),
            "t_sc_c": y.t_sc_c.is_finite().then_some(y.t_sc_c),
            "t_sh_c": y.t_sh_c.iter().map(|v| v.is_finite().then_some(*v)).collect::<Vec<_>>(),
        })
        .to_string();
        let mut reply = None;
        let mut kill = *planned_kill;
        while reply.is_none() {
            let mut s = match service.take() {
                Some(s) => s,
                None => Service::spawn(&serve, &serve_args, &stderr)?,
            };
            if !s.send(&request) {
                return Err(format!(
                    "sample {k}: the service is not reading its input (see {})",
                    stderr.display()
                ));
            }
            let Some(how) = kill.take() else {
                match s.replies.recv_timeout(Duration::from_secs(900)) {
                    Ok(r) => reply = Some(r),
                    Err(_) => {
                        return Err(format!(
                            "sample {k}: the service gave no reply (see {})",
                            stderr.display()
                        ))
                    }
                }
                service = Some(s);
                break;
            };
            // Wait for the kill instant (or the reply, whichever comes first).
            let mut answered = None;
            match how {
                KillAt::StateWrite => {
                    let give_up = Instant::now() + Duration::from_secs(900);
                    while !temp.exists() && Instant::now() < give_up {
                        match s.replies.try_recv() {
                            Ok(r) => {
                                answered = Some(r);
                                break;
                            }
                            Err(_) => std::thread::sleep(Duration::from_micros(20)),
                        }
                    }
                }
                KillAt::After(d) => match s.replies.recv_timeout(d) {
                    Ok(r) => answered = Some(r),
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => {
                        return Err(format!("sample {k}: the service died by itself"))
                    }
                },
            }
            let temp_present_at_kill = temp.exists();
            let late = s.kill();
            let phase = match (&answered, &late) {
                (Some(_), _) => "after its reply",
                (None, Some(_)) => "as it replied",
                (None, None) if temp_present_at_kill => "during the state write",
                (None, None) => "during the step",
            };
            if phase == "during the state write" {
                in_write += 1;
            }
            restarts += 1;
            // The next pass starts the service again; with a reply received, the request
            // is not resent and the restart is checked at the next sample.
            reply = answered.or(late);
            let restart = if reply.is_some() {
                "next sample"
            } else {
                "request resent"
            };
            writeln!(
                kills_out,
                "{k},{},{phase},{temp_present_at_kill},{restart}",
                match how {
                    KillAt::StateWrite => "state-write".to_string(),
                    KillAt::After(d) => format!("after-{}us", d.as_micros()),
                }
            )
            .map_err(io)?;
        }
        let reply = reply.expect("answered");
        let v: serde_json::Value = serde_json::from_str(&reply)
            .map_err(|e| format!("sample {k}: reply is not JSON ({e}): {reply}"))?;
        if v["status"] != "ok" {
            return Err(format!(
                "sample {k}: the service refused a good request: {reply}"
            ));
        }
        let mut u = vec![v["t_cs_c"].as_f64().ok_or("reply without t_cs_c")?];
        for z in v["t_zs_c"].as_array().ok_or("reply without t_zs_c")? {
            u.push(z.as_f64().ok_or("t_zs_c not numbers")?);
        }
        let zs: Vec<String> = u[1..].iter().map(|v| v.to_string()).collect();
        writeln!(
            setpoints,
            "{k},{},{},{},{}",
            m.t_s,
            u[0],
            zs.join(","),
            v["source"].as_str().unwrap_or("?")
        )
        .map_err(io)?;
        writeln!(replies_out, "{reply}").map_err(io)?;
        if (k + 1) % args.rss_every.max(1) == 0 || k + 1 == samples {
            if let Some(rss) = service.as_ref().and_then(Service::rss_kib) {
                writeln!(
                    rss_out,
                    "{},{:.4},{rss},{:.1}",
                    k + 1,
                    (k + 1) as f64 / 288.0,
                    clock.elapsed().as_secs_f64()
                )
                .map_err(io)?;
                rss_out.flush().map_err(io)?;
            }
        }
        if (k + 1) % 288 == 0 {
            setpoints.flush().map_err(io)?;
            replies_out.flush().map_err(io)?;
            eprintln!(
                "drive_service: day {} done, {:.0} s",
                (k + 1) / 288,
                clock.elapsed().as_secs_f64()
            );
        }
        faults.valves(k, &mut sim);
        m = sim.advance(&u, &env).map_err(|e| format!("plant: {e}"))?;
    }
    setpoints.flush().map_err(io)?;
    replies_out.flush().map_err(io)?;
    if let Some(s) = service {
        drop(s.stdin);
        let mut child = s.child;
        let status = child.wait().map_err(io)?;
        if !status.success() {
            return Err(format!("the service ended with {status}"));
        }
    }
    println!(
        "{samples} samples, {kills} kills ({in_write} during the state write), {restarts} \
         restarts, {:.1} s wall; results in {}",
        clock.elapsed().as_secs_f64(),
        args.out.display()
    );
    Ok(())
}

fn io(e: std::io::Error) -> String {
    e.to_string()
}
