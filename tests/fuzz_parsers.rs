//! Property tests (fuzzing, issue 9) of the input parsers: valid inputs mutated — byte
//! flips, truncation, line deletion and duplication, numeric fields replaced by NaN, inf,
//! huge, negative or empty values, JSON fields removed or retyped — must give an error or a
//! valid value, never a panic. A valid value must also get through what consumes it next
//! (the weather interpolants, the plant parameters, the MPC's NLP).
//!
//! The default run is small (a few seconds); `PROPTEST_CASES=N` sets the cases per
//! property, e.g. `PROPTEST_CASES=100000 cargo test --release --test fuzz_parsers` for a
//! campaign.

mod bad_input_support;

use std::path::Path;
use std::sync::OnceLock;

use bad_input_support::{learned_instance, miami_text, plant_instance};
use lbmpc::building::Building;
use lbmpc::experiment::MonthDay;
use lbmpc::model::{LearnedModel, LearnedModelSpec, MapForm};
use lbmpc::mpc::MpcInstance;
use lbmpc::plant::PlantParams;
use lbmpc::weather::epw::parse_epw;
use lbmpc::weather::Weather;
use proptest::prelude::*;
use proptest::sample::Index;
use serde_json::Value;

/// Cases per property: `$PROPTEST_CASES`, else `default`.
fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn config(default: u32) -> ProptestConfig {
    ProptestConfig {
        cases: cases(default),
        // Shrinking a 1 MB weather file is slow; a failure is reported with its seed anyway.
        max_shrink_iters: 256,
        ..ProptestConfig::default()
    }
}

/// Replacement text for a numeric field.
const NASTY_NUMBERS: &[&str] = &[
    "NaN",
    "nan",
    "inf",
    "-inf",
    "Infinity",
    "1e308",
    "-1e308",
    "1e999",
    "-1e999",
    "",
    " ",
    "-",
    "+",
    ".",
    "-0",
    "0",
    "-1",
    "-99999",
    "99999",
    "4294967296",
    "18446744073709551616",
    "-9223372036854775809",
    "9999",
    "99.9",
    "1e-320",
    "0x10",
    "1,5",
    "١",
    "\u{0}",
];

/// One text mutation, applied to the line-split text.
#[derive(Debug, Clone)]
enum TextEdit {
    /// XOR one byte with a non-zero mask.
    FlipByte(Index, u8),
    /// Keep only the first bytes.
    Truncate(Index),
    /// Remove a line.
    DeleteLine(Index),
    /// Repeat a line.
    DuplicateLine(Index),
    /// Swap a line with the next one.
    SwapLines(Index),
    /// Replace comma-separated field `field` of a line by a nasty number.
    ReplaceField(Index, Index, Index),
    /// Insert an arbitrary short string at a byte position.
    Insert(Index, String),
}

fn text_edit() -> impl Strategy<Value = TextEdit> {
    prop_oneof![
        1 => (any::<Index>(), 1u8..=255).prop_map(|(i, m)| TextEdit::FlipByte(i, m)),
        1 => any::<Index>().prop_map(TextEdit::Truncate),
        1 => any::<Index>().prop_map(TextEdit::DeleteLine),
        1 => any::<Index>().prop_map(TextEdit::DuplicateLine),
        1 => any::<Index>().prop_map(TextEdit::SwapLines),
        3 => (any::<Index>(), any::<Index>(), any::<Index>())
            .prop_map(|(l, f, v)| TextEdit::ReplaceField(l, f, v)),
        1 => (any::<Index>(), "\\PC{0,6}").prop_map(|(i, s)| TextEdit::Insert(i, s)),
    ]
}

/// Applies `edit`; line indices are drawn from `focus` lines when given (the header), else
/// from the whole text.
fn apply_text(text: &[u8], edit: &TextEdit, focus: Option<usize>) -> Vec<u8> {
    let lines: Vec<&[u8]> = text.split_inclusive(|&b| b == b'\n').collect();
    let pick = |i: &Index| match focus {
        Some(n) => i.index(n.min(lines.len()).max(1)),
        None => i.index(lines.len().max(1)),
    };
    let join = |ls: Vec<&[u8]>| ls.concat();
    match edit {
        TextEdit::FlipByte(i, m) => {
            let mut t = text.to_vec();
            if !t.is_empty() {
                let k = i.index(t.len());
                t[k] ^= m;
            }
            t
        }
        TextEdit::Truncate(i) => text[..i.index(text.len() + 1)].to_vec(),
        TextEdit::DeleteLine(i) => {
            let k = pick(i);
            let mut ls = lines.clone();
            if k < ls.len() {
                ls.remove(k);
            }
            join(ls)
        }
        TextEdit::DuplicateLine(i) => {
            let k = pick(i);
            let mut ls = lines.clone();
            if k < ls.len() {
                ls.insert(k, lines[k]);
            }
            join(ls)
        }
        TextEdit::SwapLines(i) => {
            let k = pick(i);
            let mut ls = lines.clone();
            if k + 1 < ls.len() {
                ls.swap(k, k + 1);
            }
            join(ls)
        }
        TextEdit::ReplaceField(l, f, v) => {
            let k = pick(l);
            let Some(line) = lines.get(k) else {
                return text.to_vec();
            };
            let s = String::from_utf8_lossy(line);
            let body = s.trim_end_matches(['\r', '\n']);
            let end = &s[body.len()..];
            let mut fields: Vec<&str> = body.split(',').collect();
            let fi = f.index(fields.len());
            fields[fi] = NASTY_NUMBERS[v.index(NASTY_NUMBERS.len())];
            let new_line = format!("{}{end}", fields.join(","));
            let mut out = Vec::with_capacity(text.len() + 32);
            for (j, l) in lines.iter().enumerate() {
                if j == k {
                    out.extend_from_slice(new_line.as_bytes());
                } else {
                    out.extend_from_slice(l);
                }
            }
            out
        }
        TextEdit::Insert(i, s) => {
            let mut t = text.to_vec();
            let k = i.index(t.len() + 1);
            t.splice(k..k, s.bytes());
            t
        }
    }
}

fn miami() -> &'static [u8] {
    static TEXT: OnceLock<Vec<u8>> = OnceLock::new();
    TEXT.get_or_init(|| miami_text().into_bytes())
}

/// Parses mutated EPW bytes; a valid result must build a `Weather` and sample finitely.
fn check_epw(bytes: &[u8]) {
    let text = String::from_utf8_lossy(bytes);
    if let Ok(data) = parse_epw(&text, Path::new("fuzz.epw")) {
        assert_eq!(data.records.len(), 8760);
        let w = Weather::from_hourly("fuzz", data.location, data.calendar, data.records)
            .expect("a parsed EPW year is a valid Weather");
        for t in [0.0, 1.5e7, 3.15e7] {
            let s = w.at(t);
            assert!(s.t_amb_c.is_finite() && s.ghi_w_per_m2 >= 0.0, "{s:?}");
            assert!(w.facade_irradiance_w_per_m2(t, 90.0).is_finite());
        }
    }
}

proptest! {
    #![proptest_config(config(16))]

    #[test]
    fn epw_mutations_anywhere_never_panic(edits in prop::collection::vec(text_edit(), 1..4)) {
        let mut t = miami().to_vec();
        for e in &edits {
            t = apply_text(&t, e, None);
        }
        check_epw(&t);
    }

    #[test]
    fn epw_header_mutations_never_panic(edits in prop::collection::vec(text_edit(), 1..4)) {
        let mut t = miami().to_vec();
        for e in &edits {
            // The 8 header lines and the first data rows.
            t = apply_text(&t, e, Some(10));
        }
        check_epw(&t);
    }
}

/// One JSON mutation at the node `at` (an index into the value's nodes in document order).
#[derive(Debug, Clone)]
enum JsonEdit {
    /// Remove the node from its parent object or array.
    Remove(Index),
    /// Replace the node by another value.
    Replace(Index, Value),
    /// Duplicate an array element (or nothing).
    DuplicateElement(Index),
}

fn nasty_value() -> impl Strategy<Value = Value> {
    prop_oneof![
        Just(Value::Null),
        Just(Value::Bool(true)),
        Just(Value::String("NaN".into())),
        Just(Value::String(String::new())),
        Just(serde_json::json!([])),
        Just(serde_json::json!({})),
        Just(serde_json::json!(0)),
        Just(serde_json::json!(-1)),
        Just(serde_json::json!(-1.0e300)),
        Just(serde_json::json!(1.0e300)),
        Just(serde_json::json!(f64::MIN_POSITIVE)),
        Just(serde_json::json!(u64::MAX)),
        Just(serde_json::json!(i64::MIN)),
        Just(serde_json::json!(4_294_967_296_u64)),
        Just(serde_json::json!([1.0, 2.0])),
        Just(serde_json::json!([[0, 1]])),
        any::<f64>()
            .prop_filter("finite", |v| v.is_finite())
            .prop_map(|v| serde_json::json!(v)),
        any::<i64>().prop_map(|v| serde_json::json!(v)),
        "\\PC{0,8}".prop_map(Value::String),
    ]
}

fn json_edit() -> impl Strategy<Value = JsonEdit> {
    prop_oneof![
        1 => any::<Index>().prop_map(JsonEdit::Remove),
        3 => (any::<Index>(), nasty_value()).prop_map(|(i, v)| JsonEdit::Replace(i, v)),
        1 => any::<Index>().prop_map(JsonEdit::DuplicateElement),
    ]
}

/// JSON pointers of every node below the root, in document order.
fn pointers(v: &Value, here: String, out: &mut Vec<String>) {
    match v {
        Value::Object(m) => {
            for (k, c) in m {
                let p = format!("{here}/{}", k.replace('~', "~0").replace('/', "~1"));
                out.push(p.clone());
                pointers(c, p, out);
            }
        }
        Value::Array(a) => {
            for (i, c) in a.iter().enumerate() {
                let p = format!("{here}/{i}");
                out.push(p.clone());
                pointers(c, p, out);
            }
        }
        _ => {}
    }
}

fn apply_json(v: &mut Value, edit: &JsonEdit) {
    let mut ps = Vec::new();
    pointers(v, String::new(), &mut ps);
    if ps.is_empty() {
        return;
    }
    let (idx, p) = match edit {
        JsonEdit::Remove(i) | JsonEdit::Replace(i, _) | JsonEdit::DuplicateElement(i) => {
            let p = ps[i.index(ps.len())].clone();
            (i, p)
        }
    };
    let _ = idx;
    let (parent, last) = p.rsplit_once('/').expect("pointers start with /");
    match edit {
        JsonEdit::Replace(_, new) => {
            if let Some(n) = v.pointer_mut(&p) {
                *n = new.clone();
            }
        }
        JsonEdit::Remove(_) | JsonEdit::DuplicateElement(_) => {
            let dup = matches!(edit, JsonEdit::DuplicateElement(_));
            match v.pointer_mut(parent) {
                Some(Value::Object(m)) if !dup => {
                    m.remove(&last.replace("~1", "/").replace("~0", "~"));
                }
                Some(Value::Array(a)) => {
                    let k: usize = last.parse().expect("array index");
                    if dup {
                        let e = a[k].clone();
                        a.insert(k, e);
                    } else {
                        a.remove(k);
                    }
                }
                _ => {}
            }
        }
    }
}

/// A JSON document mutated structurally, then possibly as text.
fn mutate_json(base: &Value, edits: &[JsonEdit], text_edits: &[TextEdit]) -> Vec<u8> {
    let mut v = base.clone();
    for e in edits {
        apply_json(&mut v, e);
    }
    let mut t = serde_json::to_vec_pretty(&v).expect("serialises");
    for e in text_edits {
        t = apply_text(&t, e, None);
    }
    t
}

fn office5_value() -> &'static Value {
    static V: OnceLock<Value> = OnceLock::new();
    V.get_or_init(|| serde_json::from_str(&Building::office5().to_json_string()).unwrap())
}

fn instance_values() -> &'static [Value; 2] {
    static V: OnceLock<[Value; 2]> = OnceLock::new();
    V.get_or_init(|| {
        [
            serde_json::to_value(plant_instance(2)).unwrap(),
            serde_json::to_value(learned_instance(2)).unwrap(),
        ]
    })
}

proptest! {
    #![proptest_config(config(256))]

    #[test]
    fn building_json_mutations_never_panic(
        edits in prop::collection::vec(json_edit(), 0..4),
        text_edits in prop::collection::vec(text_edit(), 0..2),
    ) {
        let t = mutate_json(office5_value(), &edits, &text_edits);
        let text = String::from_utf8_lossy(&t);
        if let Ok(b) = Building::from_json_str(&text) {
            // A valid building builds the plant and the learned model.
            PlantParams::from_building(&b).expect("a validated building has plant parameters");
            for form in [MapForm::Bounded, MapForm::ZoneAware, MapForm::Paper] {
                LearnedModel::new(LearnedModelSpec::from_building(&b, form))
                    .expect("a validated building has a learned model");
            }
            let back = Building::from_json_str(&b.to_json_string());
            prop_assert_eq!(back, Ok(b));
        }
    }

    #[test]
    fn instance_json_mutations_never_panic(
        learned in any::<bool>(),
        edits in prop::collection::vec(json_edit(), 0..4),
        text_edits in prop::collection::vec(text_edit(), 0..2),
    ) {
        let base = &instance_values()[usize::from(learned)];
        let t = mutate_json(base, &edits, &text_edits);
        let text = String::from_utf8_lossy(&t);
        if let Ok(inst) = MpcInstance::from_json(&text, "fuzz.json") {
            // A valid instance builds its NLP and loads its data (no Ipopt solve here).
            let mut mpc = inst.build_mpc().expect("a validated instance builds its MPC");
            mpc.load_with_cold_guess(&inst.mpc_input())
                .expect("a validated instance loads");
        }
    }

    #[test]
    fn month_day_never_panics_and_round_trips(
        s in prop_oneof![
            "\\PC{0,8}",
            "[0-9+\\- ]{0,7}",
            "[0-9]{1,3}-[0-9]{1,3}",
        ]
    ) {
        if let Ok(d) = s.parse::<MonthDay>() {
            prop_assert!(d.t_s().is_finite() && d.t_s() >= 0.0 && d.t_s() < 365.0 * 86400.0);
            prop_assert_eq!(d.to_string().parse::<MonthDay>().ok(), Some(d));
        }
    }
}
