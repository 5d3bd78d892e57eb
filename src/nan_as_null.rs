//! JSON has no NaN: serde_json writes a non-finite `f64` as `null`. These read `null` back
//! as NaN, so reports with "no value" fields (a prediction start that diverged, a run
//! without solves) survive the round trip through `summary.json` (the figures read it).

use serde::{Deserialize, Deserializer};

/// An `f64` field: `null` → NaN.
pub fn f64<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// A `Vec<f64>` field: each `null` → NaN.
pub fn vec<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    Ok(Vec::<Option<f64>>::deserialize(d)?
        .into_iter()
        .map(|v| v.unwrap_or(f64::NAN))
        .collect())
}
