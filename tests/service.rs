//! The controller service (issue 19): bad requests get error replies and the service keeps
//! answering; a repeated sample gets its stored reply byte for byte, also after a restart;
//! a bad state file stops the service with exit 2, naming the file and keeping it; and the
//! setpoints of a run killed with SIGKILL at seeded instants (some during the state write)
//! equal those of an uninterrupted run, bit for bit.

mod bad_input_support;

use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};

use bad_input_support::{example, temp_dir};
use lbmpc::adaptive::{AdaptiveController, AdaptiveSettings, Identification};
use lbmpc::building::Building;
use lbmpc::mhe::MheSettings;
use lbmpc::mpc::{MpcForecast, MpcSettings};
use lbmpc::service::{Request, Service, Start};
use lbmpc::site::Site;
use lbmpc::weather::{Calendar, Weather};
use serde_json::{json, Value};

/// 5 June 06:00 on the embedded weather's clock.
fn t0() -> f64 {
    Calendar::t_s_of_date(6, 5).unwrap() + 6.0 * 3600.0
}

/// Small horizons, two identification samples: the MPC runs from the third request.
fn settings() -> AdaptiveSettings {
    AdaptiveSettings {
        mhe: MheSettings {
            horizon: 6,
            ..MheSettings::default()
        },
        mpc: MpcSettings {
            horizon: 12,
            ..AdaptiveSettings::default().mpc
        },
        identification: Identification {
            samples: 2,
            ..Identification::default()
        },
        ..AdaptiveSettings::default()
    }
}

fn site() -> Site {
    Site::new(Weather::embedded_june_miami(), Building::office5()).unwrap()
}

fn fresh() -> AdaptiveController {
    AdaptiveController::new(&Building::office5(), settings(), 3).unwrap()
}

/// A plausible request at sample `k` from t0.
fn request(k: usize) -> Value {
    json!({
        "t_s": t0() + 300.0 * k as f64,
        "t_zone_c": [23.5, 23.4, 23.8, 23.6, 23.5],
        "t_sc_c": 14.0,
        "t_sh_c": [14.1, 14.0, 14.2, 14.0, 14.1],
    })
}

fn reply(line: &str) -> Value {
    serde_json::from_str(line).unwrap_or_else(|e| panic!("reply is not JSON ({e}): {line}"))
}

/// Checks an error reply of `kind` whose message contains every needle.
fn assert_error(line: &str, kind: &str, needles: &[&str]) {
    let r = reply(line);
    assert_eq!(r["status"], "error", "{line}");
    assert_eq!(r["error"]["kind"], kind, "{line}");
    let message = r["error"]["message"].as_str().unwrap();
    for n in needles {
        assert!(message.contains(n), "`{n}` not in: {line}");
    }
}

#[test]
fn every_bad_request_gets_its_error_and_the_service_answers_the_next_good_one() {
    let mut s = Service::new(site(), fresh()).unwrap();
    let mut k = 0;
    let good = |s: &mut Service, k: &mut usize| {
        let r = reply(&s.handle_line(&request(*k).to_string()));
        assert_eq!(r["status"], "ok", "{r}");
        assert_eq!(r["sample"], *k, "{r}");
        *k += 1;
        r
    };
    let first = good(&mut s, &mut k);
    assert_eq!(first["source"], "excitation");

    // Malformed JSON, an unknown field, a missing field: named, with the column.
    assert_error(
        &s.handle_line("{\"t_s\": 1, "),
        "malformed_json",
        &["column"],
    );
    let mut r = request(k);
    r["t_zone"] = json!([1.0]);
    assert_error(
        &s.handle_line(&r.to_string()),
        "malformed_json",
        &["unknown field `t_zone`"],
    );
    let r = json!({"t_s": t0() + 300.0});
    assert_error(
        &s.handle_line(&r.to_string()),
        "malformed_json",
        &["missing field `t_zone_c`"],
    );
    let mut r = request(k);
    r["t_sh_c"][2] = json!("hot");
    assert_error(
        &s.handle_line(&r.to_string()),
        "malformed_json",
        &["t_sh_c[2]", "invalid type"],
    );
    good(&mut s, &mut k);

    // A wrong number of zones, in either vector.
    for field in ["t_zone_c", "t_sh_c"] {
        let mut r = request(k);
        r[field] = json!([23.0, 23.0, 23.0, 23.0]);
        assert_error(
            &s.handle_line(&r.to_string()),
            "wrong_zone_count",
            &[field, "4 values", "5 zones"],
        );
    }
    // Time going backwards; the same time again is the stored reply, byte for byte.
    let last = s.last_answered().unwrap().clone();
    let mut r = request(k);
    r["t_s"] = json!(last.t_s - 300.0);
    assert_error(
        &s.handle_line(&r.to_string()),
        "time_backwards",
        &["earlier than the last answered"],
    );
    let mut r = request(k);
    r["t_s"] = json!(last.t_s);
    r["t_zone_c"][0] = json!(30.0);
    assert_eq!(s.handle_line(&r.to_string()), last.reply);

    // The MPC runs now. A forecast too short, then one with a wrong row length.
    let f = site().learned_forecast(t0() + 300.0 * k as f64, 300.0, 12);
    let short = MpcForecast {
        disturbances: f.disturbances[..5].to_vec(),
        ..f.clone()
    };
    let mut r = request(k);
    r["forecast"] = serde_json::to_value(&short).unwrap();
    assert_error(
        &s.handle_line(&r.to_string()),
        "forecast_too_short",
        &["forecast.disturbances", "5 nodes", "needs 13"],
    );
    let mut bad = f.clone();
    bad.disturbances[3].pop();
    r["forecast"] = serde_json::to_value(&bad).unwrap();
    assert_error(
        &s.handle_line(&r.to_string()),
        "bad_forecast",
        &["forecast.disturbances[3]", "the model takes 12"],
    );
    let mut inverted = f.clone();
    inverted.comfort_c[4] = (25.0, 21.0);
    r["forecast"] = serde_json::to_value(&inverted).unwrap();
    assert_error(
        &s.handle_line(&r.to_string()),
        "bad_forecast",
        &["forecast.comfort_c[4]"],
    );
    // The same forecast, well formed and longer than needed, is used.
    let mut long = site().learned_forecast(t0() + 300.0 * k as f64, 300.0, 20);
    long.comfort_c[0] = f.comfort_c[0];
    r["forecast"] = serde_json::to_value(&long).unwrap();
    let with_forecast = reply(&s.handle_line(&r.to_string()));
    assert_eq!(with_forecast["status"], "ok", "{with_forecast}");
    assert!(
        with_forecast["mpc"]["status"].is_string(),
        "{with_forecast}"
    );
    k += 1;

    // Absurd readings are missing, with a warning each; so are non-finite ones (which
    // only an embedding caller can send: JSON has no NaN).
    let mut r = request(k);
    r["t_zone_c"][1] = json!(412.0);
    r["t_sc_c"] = json!(-273.15);
    r["t_sh_c"][4] = Value::Null;
    let absurd = reply(&s.handle_line(&r.to_string()));
    assert_eq!(absurd["status"], "ok", "{absurd}");
    let warnings = absurd["warnings"].to_string();
    assert!(warnings.contains("t_zone_c[1] = 412"), "{warnings}");
    assert!(warnings.contains("t_sc_c = -273.15"), "{warnings}");
    assert!(
        !warnings.contains("t_sh_c"),
        "null is missing, no warning: {warnings}"
    );
    k += 1;
    let mut req: Request = serde_json::from_value(request(k)).unwrap();
    req.t_zone_c[3] = Some(f64::INFINITY);
    let inf = reply(&s.handle(&req).unwrap());
    assert!(
        inf["warnings"].to_string().contains("t_zone_c[3] = inf"),
        "{inf}"
    );
    k += 1;
    req.t_s = f64::NAN;
    assert_eq!(
        s.handle(&req).unwrap_err().0,
        lbmpc::service::ErrorKind::BadTime
    );
    // A time so large that the next sample's would round to it.
    let mut r = request(k);
    r["t_s"] = json!(1e300);
    assert_error(
        &s.handle_line(&r.to_string()),
        "bad_time",
        &["1e300", "±1e12 s"],
    );

    // A gap is answered, with a warning; then the next sample as usual.
    k += 2;
    let gap = reply(&s.handle_line(&request(k).to_string()));
    assert_eq!(gap["status"], "ok", "{gap}");
    assert!(gap["warnings"].to_string().contains("900 s since"), "{gap}");
    k += 1;
    let next = reply(&s.handle_line(&request(k).to_string()));
    assert_eq!(next["status"], "ok");
    assert_eq!(next["warnings"], json!([]));
    assert_eq!(
        s.controller().samples(),
        next["sample"].as_u64().unwrap() as usize + 1,
        "only answered requests advance the controller"
    );
}

#[test]
fn a_sample_answered_before_a_crash_is_answered_with_the_same_bytes_after_the_restart() {
    let dir = temp_dir("service-replay");
    let state = dir.join("state.json");
    let mut replies = Vec::new();
    {
        let (mut s, start) = Service::open(site(), &state, || Ok(fresh())).unwrap();
        assert_eq!(start, Start::Fresh);
        for k in 0..4 {
            replies.push(s.handle_line(&request(k).to_string()));
        }
    } // the process ends here (its reply of sample 3 may not have reached the client)
      // A crash during a write leaves a temporary file beside the whole state.
    std::fs::write(lbmpc::atomic_write::temp_path(&state), "{\"torn").unwrap();
    let (mut s, start) = Service::open(site(), &state, || panic!("must resume")).unwrap();
    assert_eq!(
        start,
        Start::Resumed {
            samples: 4,
            last_t_s: Some(t0() + 900.0),
            removed_temp: true
        }
    );
    assert_eq!(s.handle_line(&request(3).to_string()), replies[3]);
    // And the controller goes on as if nothing happened: the same setpoints as one that
    // never stopped (the wall times differ, of course).
    let mut uninterrupted = Service::new(site(), fresh()).unwrap();
    for k in 0..6 {
        let a = match replies.get(k) {
            Some(r) => reply(r),
            None => reply(&s.handle_line(&request(k).to_string())),
        };
        let b = reply(&uninterrupted.handle_line(&request(k).to_string()));
        for field in ["sample", "t_cs_c", "t_zs_c", "source"] {
            assert_eq!(a[field], b[field], "sample {k}, {field}");
        }
    }
    assert_eq!(
        reply(uninterrupted.last_answered().unwrap().reply.as_str())["source"],
        "mpc"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs the serve example with `args` and `stdin`; returns (exit code, stdout, stderr).
fn serve(args: &[&str], stdin: &[u8]) -> (Option<i32>, String, String) {
    let mut child = Command::new(example("serve"))
        .args(args)
        .env_remove("RUST_BACKTRACE")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("serve starts");
    let mut input = child.stdin.take().unwrap();
    // A service that refuses to start closes its input: a broken pipe is expected then.
    let _ = input.write_all(stdin);
    drop(input);
    let out = child.wait_with_output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn assert_refused(what: &str, state: &Path, args: &[&str], needles: &[&str]) {
    let before = std::fs::read(state).unwrap();
    let (code, stdout, stderr) = serve(args, request(9).to_string().as_bytes());
    assert!(!stderr.contains("panicked"), "{what}: {stderr}");
    assert_eq!(code, Some(2), "{what}: stdout {stdout} stderr {stderr}");
    assert!(stdout.is_empty(), "{what}: answered anyway: {stdout}");
    for n in needles.iter().chain([&state.to_str().unwrap()]) {
        assert!(stderr.contains(n), "{what}: `{n}` not in {stderr}");
    }
    assert_eq!(
        std::fs::read(state).unwrap(),
        before,
        "{what}: file changed"
    );
}

#[test]
fn the_serve_process_answers_bad_lines_and_refuses_a_bad_state_file_with_exit_2() {
    let dir = temp_dir("service-refuse");
    let state = dir.join("state.json");
    let state_arg = state.to_str().unwrap();
    let args = ["--state", state_arg, "--identify-samples", "2"];
    // Bad lines (not UTF-8, not JSON, empty) between good ones: one reply per non-empty line.
    let mut input = Vec::new();
    writeln!(input, "{}", request(0)).unwrap();
    input.extend_from_slice(b"\xff\xfe{\n\n");
    writeln!(input, "not json").unwrap();
    writeln!(input, "{}", request(1)).unwrap();
    let (code, stdout, stderr) = serve(&args, &input);
    assert_eq!(code, Some(0), "{stderr}");
    let lines: Vec<Value> = stdout.lines().map(reply).collect();
    assert_eq!(lines.len(), 4, "{stdout}");
    assert_eq!(lines[0]["status"], "ok");
    assert_eq!(lines[1]["error"]["kind"], "malformed_json");
    assert_eq!(lines[2]["error"]["kind"], "malformed_json");
    assert_eq!(lines[2]["line"], 3);
    assert_eq!(lines[3]["status"], "ok");
    assert_eq!(lines[3]["sample"], 1);
    let good = std::fs::read_to_string(&state).unwrap();

    // Another building (here: office5 with one zone's floor area changed).
    let mut other = Building::office5();
    other.zones[0].floor_area_m2 *= 1.1;
    let building = dir.join("other.json");
    std::fs::write(&building, serde_json::to_string(&other).unwrap()).unwrap();
    let mut with_building = args.to_vec();
    with_building.extend(["--building", building.to_str().unwrap()]);
    assert_refused(
        "another building",
        &state,
        &with_building,
        &["written for building `office5`"],
    );
    // Corrupt, truncated, of another schema, of another controller schema.
    let cases: [(&str, String, &[&str]); 4] = [
        (
            "corrupt",
            "not a state".into(),
            &["not a JSON object", "line 1"],
        ),
        ("truncated", good[..good.len() / 2].into(), &["line 1"]),
        (
            "another schema",
            good.replacen("lbmpc.service-state/1", "lbmpc.service-state/0", 1),
            &["schema \"lbmpc.service-state/0\""],
        ),
        (
            "another controller schema",
            good.replacen("lbmpc.adaptive-state/4", "lbmpc.adaptive-state/3", 1),
            &["controller schema `lbmpc.adaptive-state/3`"],
        ),
    ];
    for (what, text, needles) in cases {
        std::fs::write(&state, text).unwrap();
        assert_refused(what, &state, &args, needles);
    }
    // The good state resumes and answers the next sample.
    std::fs::write(&state, &good).unwrap();
    let (code, stdout, stderr) = serve(&args, request(2).to_string().as_bytes());
    assert_eq!(code, Some(0), "{stderr}");
    assert!(
        stderr.contains("resumed from") && stderr.contains("after 2 samples"),
        "{stderr}"
    );
    assert_eq!(reply(stdout.trim())["sample"], 2);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs drive_service into `out` with `flags`; returns its summary line.
fn drive(out: &Path, flags: &[&str]) -> String {
    let o = Command::new(example("drive_service"))
        .arg("--out")
        .arg(out)
        .arg("--serve")
        .arg(example("serve"))
        .args(flags)
        .args(["--", "--identify-samples", "18", "--seed", "2"])
        .output()
        .expect("drive_service runs");
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "drive_service {flags:?} failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    stdout
}

#[test]
fn setpoints_of_a_run_killed_eight_times_equal_the_uninterrupted_runs_bit_for_bit() {
    let dir = temp_dir("service-crash");
    // Three hours from midnight: 18 samples of identification, 18 of MPC.
    // With the driver's sensor and valve faults: missing readings in the saved state.
    let (a, b) = (dir.join("uninterrupted"), dir.join("killed"));
    drive(&a, &["--hours", "3", "--faults", "moderate"]);
    let summary = drive(
        &b,
        &[
            "--hours",
            "3",
            "--faults",
            "moderate",
            "--kills",
            "8",
            "--kill-seed",
            "5",
        ],
    );
    assert!(summary.contains("8 kills"), "{summary}");
    let kills = std::fs::read_to_string(b.join("kills.csv")).unwrap();
    let rows: Vec<&str> = kills.lines().skip(1).collect();
    assert_eq!(rows.len(), 8, "{kills}");
    assert!(
        rows.iter()
            .filter(|r| r.contains("during the state write,true"))
            .count()
            >= 2,
        "too few kills landed in the state write:\n{kills}"
    );
    let sa = std::fs::read_to_string(a.join("setpoints.csv")).unwrap();
    let sb = std::fs::read_to_string(b.join("setpoints.csv")).unwrap();
    assert_eq!(sa.lines().count(), 37);
    assert!(sa.contains(",mpc\n"), "the MPC ran:\n{sa}");
    assert_eq!(sa, sb, "the killed run's setpoints differ");
    let resumed = std::fs::read_to_string(b.join("serve.stderr")).unwrap();
    // Every restart that got through its start-up says so; on a loaded machine a kill can
    // land in a restart's own start-up, before that line (seen once: 7 of 8).
    let n_resumed = resumed.matches("resumed from").count();
    assert!((6..=8).contains(&n_resumed), "{resumed}");
    let _ = std::fs::remove_dir_all(&dir);
}
