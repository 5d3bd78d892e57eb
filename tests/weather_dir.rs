//! Locating the shared weather files. One test only: it changes the process environment,
//! which other tests in the same binary would race with.

use lbmpc::weather::{
    shared_weather_dir, shared_weather_file, WeatherError, MIAMI_TMY3_EPW, WEATHER_DIR_ENV,
};
use std::path::Path;

#[test]
fn env_var_overrides_the_default_and_missing_files_are_explained() {
    std::env::remove_var(WEATHER_DIR_ENV);
    let default = shared_weather_dir();
    assert_eq!(
        default,
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/weather")
    );
    assert!(
        default.join(MIAMI_TMY3_EPW).is_file(),
        "the Miami TMY3 fixture should be in {} (or set {WEATHER_DIR_ENV})",
        default.display()
    );

    let empty = std::env::temp_dir().join(format!("lbmpc-weather-dir-{}", std::process::id()));
    std::fs::create_dir_all(&empty).expect("temp dir");
    std::env::set_var(WEATHER_DIR_ENV, &empty);
    assert_eq!(shared_weather_dir(), empty);
    let err = shared_weather_file(MIAMI_TMY3_EPW).unwrap_err();
    assert!(
        matches!(&err, WeatherError::MissingFile { path } if path == &empty.join(MIAMI_TMY3_EPW))
    );
    let msg = err.to_string();
    assert!(
        msg.contains(MIAMI_TMY3_EPW) && msg.contains(WEATHER_DIR_ENV),
        "{msg}"
    );
    std::env::remove_var(WEATHER_DIR_ENV);
    let _ = std::fs::remove_dir(&empty);
}
