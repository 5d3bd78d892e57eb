//! Bad input (issue 9): each malformed weather file, building description, instance file or
//! command-line option gives (a) a library error naming the file, line, field and value,
//! and (b) from the example that reads it, exit code 2 and that message on stderr, never a
//! panic. The examples are run from `<target>/<profile>/examples/` (see
//! `bad_input_support::example`).

mod bad_input_support;

use std::path::Path;

use bad_input_support::{
    learned_instance, miami_text, plant_instance, run_example, temp_dir, write, Run,
};
use lbmpc::building::{Building, BuildingError};
use lbmpc::mpc::{InstanceError, MpcInstance};
use lbmpc::weather::epw::{self, EpwError};
use lbmpc::weather::Weather;
use serde_json::{json, Value};

/// Checks a run refused its input: exit code 2, every `needle` on stderr, no panic.
fn assert_refused(what: &str, run: &Run, needles: &[&str]) {
    assert!(
        !run.stderr.contains("panicked"),
        "{what}: the example panicked:\n{}",
        run.stderr
    );
    assert_eq!(
        run.code,
        Some(2),
        "{what}: exit code {:?}, expected 2\nstderr:\n{}",
        run.code,
        run.stderr
    );
    for n in needles {
        assert!(
            run.stderr.contains(n),
            "{what}: stderr lacks `{n}`:\n{}",
            run.stderr
        );
    }
}

fn s(p: &Path) -> &str {
    p.to_str().expect("UTF-8 temp path")
}

// ---------------------------------------------------------------------------------------
// Weather files

/// The Miami text with 1-based `line` passed through `f` (the line without its end).
fn edit_line(text: &str, line: usize, f: impl Fn(&str) -> String) -> String {
    text.split_inclusive('\n')
        .enumerate()
        .map(|(i, l)| {
            if i + 1 != line {
                return l.to_string();
            }
            let body = l.trim_end_matches(['\r', '\n']);
            format!("{}{}", f(body), &l[body.len()..])
        })
        .collect()
}

/// Field `field` (1-based, as in the EPW documentation) of `line` replaced by `value`.
fn with_field(text: &str, line: usize, field: usize, value: &str) -> String {
    edit_line(text, line, |body| {
        let mut f: Vec<&str> = body.split(',').collect();
        f[field - 1] = value;
        f.join(",")
    })
}

/// Runs both examples that read weather files on `path` and checks they refuse it.
fn examples_refuse_weather(path: &Path, needles: &[&str]) {
    let out = temp_dir("bad-input-out");
    let run = run_example(
        "paper_comparison",
        &[
            "--weather",
            s(path),
            "--controllers",
            "rbc",
            "--id-days",
            "0",
            "--control-days",
            "1",
            "--jobs",
            "1",
            "--out",
            s(&out),
        ],
    );
    assert_refused("paper_comparison --weather", &run, needles);
    // With workers, the file is checked before any worker starts.
    let run = run_example(
        "paper_comparison",
        &[
            "--weather",
            s(path),
            "--controllers",
            "rbc,rbc-reset",
            "--id-days",
            "0",
            "--control-days",
            "1",
            "--jobs",
            "2",
            "--out",
            s(&out),
        ],
    );
    assert_refused("paper_comparison --weather --jobs 2", &run, needles);
    let run = run_example("identify", &["--weather", s(path), "--days", "1"]);
    assert_refused("identify --weather", &run, needles);
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn identify_names_what_is_wrong_in_an_offline_start_log() {
    let dir = temp_dir("bad-input-bms-log");
    let cases = [
        (
            "t_s,t_zone_meas_c_north\n0,21\n",
            vec!["no column `t_zone_meas_c_east`"],
        ),
        ("", vec!["no column `t_s`"]),
    ];
    for (text, needles) in cases {
        let path = write(&dir, "bms.csv", text);
        let run = run_example("identify", &["--offline-start", path.to_str().unwrap()]);
        let mut needles = needles;
        needles.push("bms.csv");
        assert_refused("identify --offline-start", &run, &needles);
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn malformed_weather_files_are_named_by_line_and_field() {
    let dir = temp_dir("bad-input-epw");
    let miami = miami_text();
    let total_lines = miami.lines().count();
    let cases: Vec<(&str, String, Vec<String>)> = vec![
        (
            "dry-bulb not a number",
            with_field(&miami, 20, 7, "abc"),
            vec![
                ":20:".into(),
                "field 7 (dry-bulb temperature)".into(),
                "`abc`".into(),
            ],
        ),
        (
            "dry-bulb NaN",
            with_field(&miami, 33, 7, "NaN"),
            vec![":33:".into(), "field 7".into(), "`NaN`".into()],
        ),
        (
            "irradiance out of range",
            with_field(&miami, 4000, 14, "-5"),
            vec![
                ":4000:".into(),
                "field 14 (global horizontal irradiance)".into(),
                "-5".into(),
            ],
        ),
        (
            "truncated last row",
            {
                let cut = miami.trim_end().rfind(',').expect("a comma");
                miami[..cut - 40].to_string()
            },
            vec![format!(":{total_lines}:"), "short data row".into()],
        ),
        (
            "deleted row",
            miami
                .split_inclusive('\n')
                .enumerate()
                .filter(|(i, _)| i + 1 != 100)
                .map(|(_, l)| l)
                .collect(),
            vec![
                ":100:".into(),
                "row is 1/4 hour 21, expected 1/4 hour 20".into(),
            ],
        ),
        (
            "no DATA PERIODS header",
            edit_line(&miami, 8, |_| "COMMENTS 3".into()),
            vec!["missing `DATA PERIODS` header".into()],
        ),
        (
            "latitude out of range",
            with_field(&miami, 1, 7, "95.0"),
            vec![":1:".into(), "latitude".into(), "`95.0`".into()],
        ),
    ];
    let mut cases: Vec<(&str, Vec<u8>, Vec<String>)> = cases
        .into_iter()
        .map(|(what, text, needles)| (what, text.into_bytes(), needles))
        .collect();
    let mut binary = miami.clone().into_bytes();
    let second_line = binary.iter().position(|&b| b == b'\n').unwrap() + 1;
    binary[second_line + 4] = 0xff;
    cases.push((
        "not text",
        binary,
        vec![":2:".into(), "not valid UTF-8".into()],
    ));
    for (i, (what, bytes, needles)) in cases.into_iter().enumerate() {
        let path = write(&dir, &format!("case{i}.epw"), bytes);
        let needles: Vec<&str> = needles.iter().map(String::as_str).collect();
        let file = path.display().to_string();
        // (a) the library error names the file and the rest.
        let err = Weather::from_epw(&path).expect_err(what).to_string();
        assert!(err.starts_with(&file), "{what}: {err}");
        for n in &needles {
            assert!(err.contains(n), "{what}: `{err}` lacks `{n}`");
        }
        // (b) the examples exit with 2 and print it.
        let mut with_file = needles.clone();
        with_file.push(&file);
        examples_refuse_weather(&path, &with_file);
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn epw_error_variants_for_typical_damage() {
    let miami = miami_text();
    let p = Path::new("m.epw");
    assert!(matches!(
        epw::parse_epw(&with_field(&miami, 9, 4, "x"), p),
        Err(EpwError::NotANumber { line: 9, .. })
    ));
    assert!(matches!(
        epw::parse_epw(&with_field(&miami, 9, 7, "99.9"), p),
        Err(EpwError::MissingValue { line: 9, .. })
    ));
    assert!(matches!(
        epw::parse_epw(&format!("{miami}{}", miami.lines().last().unwrap()), p),
        Err(EpwError::RowCount { found: 8761, .. })
    ));
}

// ---------------------------------------------------------------------------------------
// Building descriptions

fn office5_json() -> Value {
    serde_json::from_str(&Building::office5().to_json_string()).unwrap()
}

fn examples_refuse_building(path: &Path, needles: &[&str]) {
    let out = temp_dir("bad-input-out");
    for jobs in ["1", "2"] {
        let run = run_example(
            "paper_comparison",
            &[
                "--building",
                s(path),
                "--controllers",
                "rbc,rbc-reset",
                "--id-days",
                "0",
                "--control-days",
                "1",
                "--jobs",
                jobs,
                "--out",
                s(&out),
            ],
        );
        assert_refused(
            &format!("paper_comparison --building --jobs {jobs}"),
            &run,
            needles,
        );
    }
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn malformed_or_inconsistent_buildings_are_named() {
    let dir = temp_dir("bad-input-building");
    let edit = |f: &dyn Fn(&mut Value)| {
        let mut v = office5_json();
        f(&mut v);
        serde_json::to_string_pretty(&v).unwrap()
    };
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "negative floor area",
            edit(&|v| v["zones"][0]["floor_area_m2"] = json!(-1.0)),
            vec!["zone `north`", "`floor_area_m2`", "-1"],
        ),
        (
            "adjacency names an unknown zone",
            edit(&|v| v["adjacency"][3]["b"] = json!("attic")),
            vec!["adjacency 3", "unknown zone `attic`"],
        ),
        (
            "duplicate zone",
            edit(&|v| v["zones"][2]["name"] = json!("north")),
            vec!["duplicate zone name `north`", "zones 0 and 2"],
        ),
        (
            "negative capacitance",
            edit(&|v| v["construction"]["mass_capacity_j_per_m2k"] = json!(-100e3)),
            vec!["construction", "`mass_capacity_j_per_m2k`", "-100000"],
        ),
        (
            "fraction above one",
            edit(&|v| v["outdoor_air_fraction"] = json!(1.5)),
            vec!["`outdoor_air_fraction`", "[0, 1]", "1.5"],
        ),
        (
            "wrong type",
            edit(&|v| v["zones"][1]["volume_m3"] = json!("big")),
            vec!["`zones[1].volume_m3`", "invalid type", "\"big\""],
        ),
        (
            "unknown field",
            edit(&|v| v["zones"][4]["colour"] = json!("red")),
            vec!["`zones[4].colour`", "unknown field"],
        ),
        (
            "NaN literal",
            edit(&|v| v["height_m"] = json!(3.0)).replace("\"height_m\": 3.0", "\"height_m\": NaN"),
            vec!["invalid building JSON", "`height_m`: expected value"],
        ),
        (
            "missing field",
            edit(&|v| {
                v["zones"][3].as_object_mut().unwrap().remove("volume_m3");
            }),
            vec!["`zones[3]`", "missing field `volume_m3`"],
        ),
        ("empty file", String::new(), vec!["EOF while parsing"]),
    ];
    for (i, (what, text, needles)) in cases.into_iter().enumerate() {
        let path = write(&dir, &format!("case{i}.json"), &text);
        let file = path.display().to_string();
        let err = Building::from_json_file(&path).expect_err(what).to_string();
        assert!(err.contains(&file), "{what}: {err}");
        for n in &needles {
            assert!(err.contains(n), "{what}: `{err}` lacks `{n}`");
        }
        let mut with_file = needles.clone();
        with_file.push(&file);
        examples_refuse_building(&path, &with_file);
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn building_file_errors_keep_their_kind() {
    let dir = temp_dir("bad-input-building-kind");
    let mut v = office5_json();
    v["zones"][0]["volume_m3"] = json!(0.0);
    let path = write(&dir, "b.json", v.to_string());
    let e = Building::from_json_file(&path).unwrap_err();
    assert!(matches!(e, BuildingError::InFile { .. }), "{e:?}");
    assert!(matches!(
        e.without_file(),
        BuildingError::NonPositive {
            field: "volume_m3",
            ..
        }
    ));
    let _ = std::fs::remove_dir_all(dir);
}

// ---------------------------------------------------------------------------------------
// Instance files

fn instance_value(learned: bool) -> Value {
    let inst = if learned {
        learned_instance(2)
    } else {
        plant_instance(2)
    };
    serde_json::to_value(&inst).unwrap()
}

#[test]
fn the_base_instances_are_valid() {
    for learned in [false, true] {
        let text = instance_value(learned).to_string();
        MpcInstance::from_json(&text, "base.json").unwrap();
    }
}

#[test]
fn malformed_or_inconsistent_instances_are_named() {
    let dir = temp_dir("bad-input-instance");
    type Edit = Box<dyn Fn(&mut Value)>;
    let set = |ptr: &'static str, v: Value| -> Edit {
        Box::new(move |j: &mut Value| {
            *j.pointer_mut(ptr).unwrap_or_else(|| panic!("{ptr}")) = v.clone()
        })
    };
    let cases: Vec<(&str, bool, Edit, Vec<&str>)> = vec![
        (
            "xc too short",
            false,
            Box::new(|j: &mut Value| {
                j["input"]["xc"].as_array_mut().unwrap().pop();
            }),
            vec!["`input.xc` = 21 entries", "plant model needs 22"],
        ),
        (
            "null (a written NaN) in xc",
            false,
            set("/input/xc/3", Value::Null),
            vec!["`input.xc[3]`", "invalid type: null, expected f64", "line"],
        ),
        (
            "parameter vector does not fit the learned layout",
            true,
            Box::new(|j: &mut Value| {
                j["input"]["params"]
                    .as_array_mut()
                    .unwrap()
                    .push(json!(1.0));
            }),
            vec!["`input.params`", "learned model needs"],
        ),
        (
            "horizon longer than the forecast",
            false,
            set("/settings/horizon", json!(3)),
            vec![
                "`input.forecast.disturbances` = 3 nodes",
                "settings.horizon = 3 needs 4",
            ],
        ),
        (
            "disturbance row too short",
            true,
            Box::new(|j: &mut Value| {
                j["input"]["forecast"]["disturbances"][1]
                    .as_array_mut()
                    .unwrap()
                    .pop();
            }),
            vec!["`input.forecast.disturbances[1]` = 11 entries", "needs 12"],
        ),
        (
            "degree out of range",
            false,
            set("/settings/degree", json!(9)),
            vec!["`settings.degree` = 9", "1..=5"],
        ),
        (
            "zero sample time",
            false,
            set("/settings/dt_s", json!(0.0)),
            vec!["`settings.dt_s` = 0", "1..=3600 s"],
        ),
        (
            "absurd sample time (found by fuzz_parsers: the cold start looped without end)",
            false,
            set("/settings/dt_s", json!(1e300)),
            vec!["`settings.dt_s` = 1", "1..=3600 s"],
        ),
        (
            "negative comfort back-off (found by fuzz_parsers)",
            false,
            set("/settings/comfort_backoff_k", json!(-1.0)),
            vec!["`settings.comfort_backoff_k` = -1", ">= 0"],
        ),
        (
            "negative horizon",
            false,
            set("/settings/horizon", json!(-4)),
            vec!["`settings.horizon`", "invalid value: integer `-4`"],
        ),
        (
            "inverted input bounds",
            false,
            set("/settings/t_cs_bounds_c", json!([30.0, 11.0])),
            vec!["`settings.t_cs_bounds_c` = [30, 11]", "lo <= hi"],
        ),
        (
            "T_sc^u below T_sc,min",
            false,
            set("/input/forecast/t_sc_upper_c/2", json!(5.0)),
            vec![
                "`input.forecast.t_sc_upper_c[2]` = 5",
                "below settings.t_sc_min_c",
            ],
        ),
        (
            "comfort band as a scalar",
            false,
            set("/input/forecast/comfort_c/1", json!(22.0)),
            vec!["`input.forecast.comfort_c[1]`", "invalid type"],
        ),
        (
            "learned spec for another building",
            true,
            set("/model/spec/n_zones", json!(4)),
            vec!["`model.spec.n_zones` = 4", "the building has 5 zones"],
        ),
        (
            "learned spec edge out of range",
            true,
            set("/model/spec/edges/0", json!([0, 7])),
            vec!["`model.spec`", "edges[0] = (0, 7)"],
        ),
        (
            "building with a duplicate zone",
            false,
            set("/building/zones/1/name", json!("north")),
            vec!["`building`", "duplicate zone name `north`"],
        ),
        (
            "building with a negative capacitance",
            false,
            set(
                "/building/construction/mass_capacity_j_per_m2k",
                json!(-1.0),
            ),
            vec![
                "`building`",
                "`mass_capacity_j_per_m2k` must be > 0, got -1",
            ],
        ),
        (
            "other schema",
            false,
            set("/schema", json!("lbmpc.mpc-instance/0")),
            vec!["schema `lbmpc.mpc-instance/0`"],
        ),
        (
            "unknown model kind",
            false,
            set("/model", json!({"kind": "oracle"})),
            vec!["`model.kind`", "unknown variant `oracle`"],
        ),
    ];
    for (i, (what, learned, edit, needles)) in cases.into_iter().enumerate() {
        let mut v = instance_value(learned);
        edit(&mut v);
        let path = write(
            &dir,
            &format!("case{i}.json"),
            serde_json::to_string_pretty(&v).unwrap(),
        );
        let file = path.display().to_string();
        let err = MpcInstance::read(&path).expect_err(what).to_string();
        assert!(err.contains(&file), "{what}: {err}");
        for n in &needles {
            assert!(err.contains(n), "{what}: `{err}` lacks `{n}`");
        }
        let run = run_example("solve_instance", &[&file]);
        let mut with_file = needles.clone();
        with_file.push(&file);
        assert_refused(&format!("solve_instance ({what})"), &run, &with_file);
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_warm_start_that_does_not_fit_the_nlp_is_refused() {
    let dir = temp_dir("bad-input-warm");
    let mut v = instance_value(false);
    v["warm_start"] = json!({"x": [1.0, 2.0], "lambda": [], "z_lower": [], "z_upper": []});
    let path = write(&dir, "warm.json", v.to_string());
    let inst = MpcInstance::read(&path).expect("shapes of the warm start are checked at solve");
    let err = inst.solve(true).unwrap_err();
    assert!(
        matches!(
            err,
            InstanceError::WarmStartShape {
                field: "warm_start.x",
                got: 2,
                ..
            }
        ),
        "{err:?}"
    );
    let run = run_example("solve_instance", &[s(&path), "--warm"]);
    assert_refused(
        "solve_instance --warm",
        &run,
        &["`warm_start.x` has 2 entries", s(&path)],
    );
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn solve_instance_refuses_ipopt_options_ipopt_or_the_solver_would_refuse() {
    let dir = temp_dir("bad-input-option");
    let path = write(&dir, "ok.json", instance_value(false).to_string());
    for (option, needles) in [
        ("no_such_option=1", vec!["Ipopt options", "no_such_option"]),
        ("tol=abc", vec!["Ipopt options", "tol"]),
        (
            "warm_start_init_point=yes",
            vec!["warm_start_init_point", "set by the solver"],
        ),
        ("tol", vec!["--option", "`tol` is not NAME=VALUE"]),
    ] {
        let run = run_example("solve_instance", &[s(&path), "--option", option]);
        assert_refused(&format!("solve_instance --option {option}"), &run, &needles);
    }
    // A good option on top of the instance's solves (exit 0).
    let run = run_example("solve_instance", &[s(&path), "--option", "max_iter=50"]);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_recorded_failed_solve_reads_back() {
    // serde_json writes a failed solve's NaN objective as null; the file must still read.
    let mut v = instance_value(false);
    v["solution"] = json!({
        "objective": null, "u": null, "plan": [], "status": "InternalError",
        "ipopt_code": -199, "iterations": 0, "wall_time_ms": 3.0, "warm": false
    });
    let inst = MpcInstance::from_json(&v.to_string(), "failed.json").unwrap();
    assert!(inst.solution.unwrap().objective.is_nan());
}

#[test]
fn an_unrepresentable_deadline_does_not_panic() {
    // `deadline` is {secs, nanos}; u64::MAX seconds cannot be added to an Instant.
    let mut v = instance_value(false);
    v["settings"]["deadline"] = json!({"secs": u64::MAX, "nanos": 0});
    let inst = MpcInstance::from_json(&v.to_string(), "deadline.json").unwrap();
    let step = inst.solve(false).expect("solves");
    assert!(step.status.is_success(), "{:?}", step.status);
}

// ---------------------------------------------------------------------------------------
// Command lines

#[test]
fn unknown_options_and_bad_values_exit_with_2() {
    let cases: &[(&str, &[&str], &[&str])] = &[
        (
            "paper_comparison",
            &["--bogus"],
            &["unexpected argument '--bogus'"],
        ),
        (
            "paper_comparison",
            &["--control-start", "02-30"],
            &["--control-start", "02-30", "no such date"],
        ),
        (
            "paper_comparison",
            &["--control-days", "0"],
            &["--control-days", "0"],
        ),
        (
            "paper_comparison",
            &["--id-days", "99999"],
            &["--id-days", "99999"],
        ),
        ("paper_comparison", &["--jobs", "0"], &["--jobs", "0"]),
        ("paper_comparison", &["--seed", "-1"], &["'-1'"]),
        (
            "paper_comparison",
            &["--controllers", "rbc,fuzzy", "--jobs", "1"],
            &["unknown controller `fuzzy`"],
        ),
        (
            "paper_comparison",
            &["--mhe-pp", "mass=10"],
            &["--mhe-pp", "`mass` is not a parameter group"],
        ),
        (
            "paper_comparison",
            &["--mhe-pp", "c=-3"],
            &["--mhe-pp", "`-3` is not a weight"],
        ),
        (
            "paper_comparison",
            &["--mhe-pp", "c"],
            &["--mhe-pp", "`c` is not GROUP=W"],
        ),
        (
            "paper_comparison",
            &["--lbmpc-tcs-tiebreak=-0.01"],
            &[
                "--lbmpc-tcs-tiebreak",
                "`-0.01` is not a finite number >= 0",
            ],
        ),
        (
            "paper_comparison",
            &["--cooling-input", "capped"],
            &["--cooling-input", "unknown cooling input `capped`"],
        ),
        (
            "identify",
            &["--cooling-input", "raw"],
            &["--cooling-input", "unknown cooling input `raw`"],
        ),
        (
            "identify",
            &["--hidden", "0"],
            &["--hidden", "'0'", "1..=16"],
        ),
        (
            "paper_comparison",
            &["--hidden", "17"],
            &["--hidden", "'17'", "1..=16"],
        ),
        (
            "identify",
            &["--monotone-setpoints", "yes"],
            &["--monotone-setpoints", "'yes'"],
        ),
        (
            "paper_comparison",
            &["--mhe-idle-hold", "0.5"],
            &[
                "--mhe-idle-hold",
                "idle_hold.factor = 0.5",
                "must be finite and >= 1",
            ],
        ),
        (
            "identify",
            &["--idle-hold", "100:zero"],
            &["--idle-hold", "`zero` is not a threshold in K"],
        ),
        (
            "paper_comparison",
            &["--mhe-memory=-1"],
            &["--mhe-memory", "is not a weight"],
        ),
        (
            "identify",
            &["--memory", "-1"],
            &["memory.weight", "must be finite and >= 0"],
        ),
        (
            "identify",
            &["--bogus", "1"],
            &["unexpected argument '--bogus'"],
        ),
        (
            "identify",
            &["--days", "NaN"],
            &["--days", "'NaN'", "finite"],
        ),
        (
            "identify",
            &["--days", "-2"],
            &["--days", "'-2'", "must lie in"],
        ),
        ("identify", &["--start", "13-01"], &["--start", "'13-01'"]),
        (
            "identify",
            &["--form", "bonded"],
            &["--form", "unknown map form `bonded`"],
        ),
        (
            "identify",
            &["--horizon", "0"],
            &["--horizon", "'0'", "1..=10000"],
        ),
        ("identify", &["--pw-zone", "-1"], &["MHE settings", "pw"]),
        (
            "identify",
            &["--control-pp-lead", "1.5"],
            &["--control-pp-lead", "'1.5'", "must lie in [0, 1)"],
        ),
        (
            "identify",
            &["--control-pp-c", "-5"],
            &["--control-pp-c -5", "pp"],
        ),
        (
            "paper_comparison",
            &["--mhe-horizon", "0"],
            &["--mhe-horizon", "'0'", "1..=10000"],
        ),
        (
            "identify",
            &["--late-horizon", "0"],
            &["--late-horizon", "'0'", "1..=10000"],
        ),
        (
            "paper_comparison",
            &["--mhe-late-horizon", "0"],
            &["--mhe-late-horizon", "'0'", "1..=10000"],
        ),
        (
            "paper_comparison",
            &["--mhe-control-pp-lead", "2"],
            &["--mhe-control-pp-lead", "`2` is not a share in [0, 1]"],
        ),
        ("identify", &["--days"], &["--days", "a value is required"]),
        ("identify", &["extra"], &["unexpected argument 'extra'"]),
        (
            "identify",
            &["--offline-start", "/nonexistent/bms.csv"],
            &["/nonexistent/bms.csv", "No such file"],
        ),
        (
            "identify",
            &["--offline-passes", "0"],
            &["--offline-passes", "'0'", "1..=20"],
        ),
        (
            "solve_instance",
            &["--foo"],
            &["unexpected argument '--foo'"],
        ),
        (
            "solve_instance",
            &[],
            &["required arguments were not provided", "<FILE.json>"],
        ),
        (
            "solve_instance",
            &["/nonexistent/instance.json"],
            &["/nonexistent/instance.json", "No such file"],
        ),
        (
            "solve_instance",
            &["x.json", "--repeat", "0"],
            &["--repeat", "`0` is not a positive integer"],
        ),
        (
            "solve_instance",
            &["x.json", "--linear-solver", "bogus"],
            &["--linear-solver", "unknown linear solver `bogus`"],
        ),
        (
            "bench",
            &["--instances", "/nonexistent", "--only", "lbmpc,bogus"],
            &["--only", "unknown section `bogus`", "lbmpc, exmpc, mhe"],
        ),
        (
            "transcription_report",
            &["--bogus"],
            &["unexpected argument '--bogus'"],
        ),
        (
            "transcription_report",
            &["--horizon", "0"],
            &["--horizon", "'0'", "1..=10000"],
        ),
        (
            "transcription_report",
            &["--degree", "7"],
            &["--degree", "'7'", "1..=5"],
        ),
        ("hs071", &["--bogus"], &["unexpected argument '--bogus'"]),
        (
            "paper_comparison",
            &["--form", "bonded"],
            &["--form", "unknown map form `bonded`"],
        ),
    ];
    for (name, args, needles) in cases {
        let run = run_example(name, args);
        assert_refused(&format!("{name} {}", args.join(" ")), &run, needles);
    }
}

/// Writes the small EXMPC instance of these tests to `$LBMPC_SMALL_INSTANCE` (for
/// `.ci/valgrind`'s `solve_instance` run): `cargo test --release --test bad_input --
/// --ignored write_small_instance`.
#[test]
#[ignore = "a tool for .ci/valgrind, not a test"]
fn write_small_instance() {
    let path = std::env::var_os("LBMPC_SMALL_INSTANCE").expect("set LBMPC_SMALL_INSTANCE");
    plant_instance(4).write(&path).expect("writable");
}
