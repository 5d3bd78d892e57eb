//! Shared by `tests/bad_input.rs` and `tests/fuzz_parsers.rs`: valid inputs to corrupt,
//! temporary files, and the example binaries built beside the test.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};

use lbmpc::building::Building;
use lbmpc::model::{LearnedModel, LearnedModelSpec, MapForm};
use lbmpc::mpc::{ModelKind, MpcForecast, MpcInput, MpcInstance, MpcSettings};
use lbmpc::plant::PlantParams;
use lbmpc::weather::{weather_file, MIAMI_TMY3_EPW};

/// The Miami TMY3 text (from `data/weather`).
pub fn miami_text() -> String {
    let path = weather_file(MIAMI_TMY3_EPW).unwrap_or_else(|e| panic!("fixture: {e}"));
    std::fs::read_to_string(path).expect("readable Miami EPW")
}

/// A directory of its own under the system temp dir (process id and a counter), created.
pub fn temp_dir(tag: &str) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let dir = std::env::temp_dir().join(format!(
        "lbmpc-{tag}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&dir).expect("temp dir writable");
    dir
}

/// Writes `contents` to `dir/name` and returns the path.
pub fn write(dir: &Path, name: &str, contents: impl AsRef<[u8]>) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, contents).expect("temp file writable");
    path
}

/// Constant forecast over `horizon` samples with disturbance vector `d`.
fn forecast(horizon: usize, d: Vec<f64>) -> MpcForecast {
    MpcForecast {
        disturbances: vec![d; horizon + 1],
        comfort_c: vec![(21.0, 24.0); horizon + 1],
        t_sc_upper_c: vec![30.0; horizon + 1],
    }
}

/// A small valid EXMPC instance (office5, plant model, horizon `horizon`): a warm June
/// afternoon with the plant at 24 °C.
pub fn plant_instance(horizon: usize) -> MpcInstance {
    let b = Building::office5();
    let n = b.n_zones();
    let params = PlantParams::from_building(&b).expect("office5 is valid");
    let xc = params.initial_state(24.0);
    let mut d = vec![30.0];
    d.extend(
        b.zones
            .iter()
            .map(|z| if z.is_perimeter() { 150.0 } else { 0.0 }),
    );
    d.extend(b.zones.iter().map(|z| 8.0 * z.floor_area_m2));
    d.extend(vec![0.0; n]);
    let f = forecast(horizon, d);
    let mut u_prev = vec![18.0];
    u_prev.extend(vec![12.0; n]);
    let settings = MpcSettings {
        horizon,
        ..MpcSettings::default()
    };
    let input = MpcInput {
        xc: &xc,
        xd: &[],
        params: &[],
        u_prev: &u_prev,
        forecast: &f,
    };
    MpcInstance::new(&b, ModelKind::Plant, &settings, 0.0, &input, None, None)
}

/// A small valid LBMPC instance (office5, learned model with random parameters).
pub fn learned_instance(horizon: usize) -> MpcInstance {
    let b = Building::office5();
    let n = b.n_zones();
    let spec = LearnedModelSpec::from_building(&b, MapForm::Bounded);
    let model = LearnedModel::new(spec.clone()).expect("office5 spec is valid");
    let params = model.random_params(1);
    let xc = vec![24.0; n];
    let mut xd = vec![16.0];
    xd.extend(vec![17.0; n]);
    let mut d = vec![30.0, 500.0];
    d.extend(b.zones.iter().map(|z| 8.0 * z.floor_area_m2));
    d.extend(
        b.zones
            .iter()
            .map(|z| if z.is_perimeter() { 300.0 } else { 0.0 }),
    );
    let f = forecast(horizon, d);
    let mut u_prev = vec![18.0];
    u_prev.extend(vec![12.0; n]);
    let settings = MpcSettings {
        horizon,
        ..MpcSettings::default()
    };
    let input = MpcInput {
        xc: &xc,
        xd: &xd,
        params: &params,
        u_prev: &u_prev,
        forecast: &f,
    };
    MpcInstance::new(
        &b,
        ModelKind::Learned { spec },
        &settings,
        0.0,
        &input,
        None,
        None,
    )
}

/// Site variable naming a directory to take the example binaries from instead.
pub const EXAMPLES_DIR_ENV: &str = "LBMPC_EXAMPLES_DIR";

/// The path of example `name`: in `$LBMPC_EXAMPLES_DIR` when set (for a target directory
/// shared by several checkouts, where `examples/NAME` is whichever was built last), else
/// where `cargo test` (or `cargo build --examples`) puts it, `<target>/<profile>/examples/`,
/// found from this test binary (`<profile>/deps/…`).
pub fn example(name: &str) -> PathBuf {
    let dir = match std::env::var_os(EXAMPLES_DIR_ENV) {
        Some(d) if !d.is_empty() => PathBuf::from(d),
        _ => {
            let exe = std::env::current_exe().expect("current_exe");
            exe.parent()
                .and_then(Path::parent)
                .unwrap_or_else(|| panic!("test binary {} is not in <profile>/deps", exe.display()))
                .join("examples")
        }
    };
    let path = dir.join(format!("{name}{}", std::env::consts::EXE_SUFFIX));
    assert!(
        path.is_file(),
        "example binary `{name}` not found at {} — `cargo test` builds the examples when it \
         runs every target; with `--test NAME` alone, build them first with the same profile \
         (e.g. `cargo build --release --examples`), or set {EXAMPLES_DIR_ENV}",
        path.display()
    );
    path
}

/// What a run of an example gave.
#[derive(Debug)]
pub struct Run {
    /// Exit code (None if killed by a signal).
    pub code: Option<i32>,
    /// Standard error.
    pub stderr: String,
    /// Standard output.
    pub stdout: String,
}

/// Runs example `name` with `args` (standard input closed, `RUST_BACKTRACE` unset).
pub fn run_example(name: &str, args: &[&str]) -> Run {
    let out = Command::new(example(name))
        .args(args)
        .env_remove("RUST_BACKTRACE")
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap_or_else(|e| panic!("running example {name}: {e}"));
    Run {
        code: out.status.code(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
    }
}
