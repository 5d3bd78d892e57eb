//! Locating the weather files: the bundled `data/weather` directory, which
//! `$LBMPC_WEATHER_DIR` may precede, and the checksums of the bundled files. One test
//! changes the process environment, so this binary holds no other test that reads it.

use lbmpc::weather::{
    bundled_weather_dir, weather_dirs, weather_file, WeatherError, MIAMI_TMY3_EPW, TAMPA_TMY3_EPW,
    WEATHER_DIR_ENV,
};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// A fresh empty directory under the system's temporary one.
fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lbmpc-weather-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

#[test]
fn the_bundled_files_are_found_first_unless_the_env_dir_holds_the_name() {
    std::env::remove_var(WEATHER_DIR_ENV);
    let bundled = bundled_weather_dir();
    assert_eq!(
        bundled,
        Path::new(env!("CARGO_MANIFEST_DIR")).join("data/weather")
    );
    assert_eq!(weather_dirs(), vec![bundled.clone()]);
    assert_eq!(
        weather_file(MIAMI_TMY3_EPW).unwrap(),
        bundled.join(MIAMI_TMY3_EPW)
    );

    // The variable adds a directory in front; a name it lacks still comes from data/.
    let own = temp_dir("own");
    std::fs::write(own.join(TAMPA_TMY3_EPW), "replacement").unwrap();
    std::env::set_var(WEATHER_DIR_ENV, &own);
    assert_eq!(weather_dirs(), vec![own.clone(), bundled.clone()]);
    assert_eq!(
        weather_file(TAMPA_TMY3_EPW).unwrap(),
        own.join(TAMPA_TMY3_EPW)
    );
    assert_eq!(
        weather_file(MIAMI_TMY3_EPW).unwrap(),
        bundled.join(MIAMI_TMY3_EPW)
    );

    // A name found nowhere: the error lists every path tried.
    let err = weather_file("nowhere.epw").unwrap_err();
    let WeatherError::MissingFile { searched } = &err else {
        panic!("expected MissingFile, got {err}");
    };
    assert_eq!(
        searched,
        &vec![own.join("nowhere.epw"), bundled.join("nowhere.epw")]
    );
    let msg = err.to_string();
    assert!(
        msg.contains(&own.join("nowhere.epw").display().to_string())
            && msg.contains(&bundled.join("nowhere.epw").display().to_string())
            && msg.contains(WEATHER_DIR_ENV),
        "{msg}"
    );

    // An empty variable counts as unset.
    std::env::set_var(WEATHER_DIR_ENV, "");
    assert_eq!(weather_dirs(), vec![bundled]);
    std::env::remove_var(WEATHER_DIR_ENV);
    let _ = std::fs::remove_dir_all(&own);
}

/// The committed files are the published ones: every line of `data/weather/SHA256SUMS`
/// matches its file, and both TMY3 files are listed.
#[test]
fn the_bundled_files_match_their_checksums() {
    let dir = bundled_weather_dir();
    let sums = std::fs::read_to_string(dir.join("SHA256SUMS")).expect("SHA256SUMS");
    let mut checked = Vec::new();
    for (i, line) in sums.lines().enumerate() {
        let (hex, name) = line
            .split_once("  ")
            .unwrap_or_else(|| panic!("SHA256SUMS line {}: `{line}`", i + 1));
        let bytes = std::fs::read(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        let digest: String = Sha256::digest(&bytes)
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        assert_eq!(digest, hex, "{name}: checksum");
        checked.push(name.to_string());
    }
    checked.sort();
    assert_eq!(checked, vec![MIAMI_TMY3_EPW, TAMPA_TMY3_EPW]);
}
