//! How `echo` shows a message: one JSON object per message (`ProcessStats::name` as text,
//! `_reserved` hidden, a sweep's points included on request) or the same fields as one
//! `key=value` line.

use serde::Serialize;
use serde_json::Value;

use super::any::Message;

/// A message's fields as JSON, showing `ProcessStats::name` as text and hiding `_reserved`.
pub fn to_value<T: Serialize>(m: &T) -> Value {
    let mut v = serde_json::to_value(m).unwrap_or(Value::Null);
    if let Value::Object(map) = &mut v {
        map.remove("_reserved");
        if let Some(Value::Array(bytes)) = map.get("name") {
            let b: Vec<u8> = bytes
                .iter()
                .filter_map(|x| x.as_u64())
                .map(|x| x as u8)
                .collect();
            let end = b.iter().position(|&c| c == 0).unwrap_or(b.len());
            let text = String::from_utf8_lossy(&b[..end]).into_owned();
            map.insert("name".into(), Value::String(text));
        }
    }
    v
}

/// A bolt status with its code's name beside it (`status_name`: `green`, …, `unknown`).
fn bolt_value(b: &crate::contract::BoltStatus) -> Value {
    let mut v = to_value(b);
    if let Value::Object(map) = &mut v {
        let name = crate::contract::bolt_status::name(b.status);
        map.insert("status_name".into(), Value::from(name));
    }
    v
}

/// The fields of `v` as `key=value` separated by spaces.
pub fn text_line(v: &Value) -> String {
    match v {
        Value::Object(map) => map
            .iter()
            .map(|(k, x)| format!("{k}={x}"))
            .collect::<Vec<_>>()
            .join(" "),
        other => other.to_string(),
    }
}

/// One line for `m`: JSON (a sweep with every point) or text (a sweep with its frequency span).
pub fn line(m: &Message<'_>, json: bool) -> String {
    let v = match m {
        Message::Accel(x) => to_value(x),
        Message::Tip(x) => to_value(x),
        Message::Bolts(x) => bolt_value(x),
        Message::TruthTip(x) => to_value(x),
        Message::TruthBolts(x) => to_value(x),
        Message::Stats(x) => to_value(x),
        Message::Sweep(h, pts) => return sweep_line(h, pts, json),
    };
    if json { v.to_string() } else { text_line(&v) }
}

fn sweep_line(
    h: &crate::contract::SweepHeader,
    pts: &[crate::contract::ImpedancePoint],
    json: bool,
) -> String {
    let mut v = to_value(h);
    if let Value::Object(map) = &mut v {
        map.insert("points_received".into(), Value::from(pts.len()));
        if json {
            map.insert(
                "points".into(),
                serde_json::to_value(pts).unwrap_or(Value::Null),
            );
            return v.to_string();
        }
    }
    let span = match (pts.first(), pts.last()) {
        (Some(a), Some(b)) => format!(" freq_hz={}..{}", a.freq_hz, b.freq_hz),
        _ => String::new(),
    };
    format!("{}{span}", text_line(&v))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::{ImpedancePoint, ProcessStats, SweepHeader};

    #[test]
    fn stats_names_show_as_text_and_reserved_fields_are_hidden() {
        let mut s = ProcessStats::default();
        s.name[..9].copy_from_slice(b"estimator");
        let v: Value = serde_json::from_str(&line(&Message::Stats(&s), true)).unwrap();
        assert_eq!(v["name"], "estimator");
        assert!(v.get("_reserved").is_none());
    }

    #[test]
    fn a_bolt_status_names_its_code_and_a_zeroed_one_is_unknown() {
        use crate::contract::{BoltStatus, bolt_status};
        let mut b = BoltStatus::default();
        let v: Value = serde_json::from_str(&line(&Message::Bolts(&b), true)).unwrap();
        assert_eq!(
            (v["status"].as_u64(), &v["status_name"]),
            (Some(0), &Value::from("unknown"))
        );
        b.status = bolt_status::RED;
        let t = line(&Message::Bolts(&b), false);
        assert!(
            t.contains("status=3") && t.contains("status_name=\"red\""),
            "{t}"
        );
    }

    #[test]
    fn a_sweep_line_has_its_points_in_json_and_its_span_in_text() {
        let h = SweepHeader {
            n_points: 2,
            ..Default::default()
        };
        let p = [
            ImpedancePoint {
                freq_hz: 10.0,
                ..Default::default()
            },
            ImpedancePoint {
                freq_hz: 20.0,
                ..Default::default()
            },
        ];
        let v: Value = serde_json::from_str(&line(&Message::Sweep(&h, &p), true)).unwrap();
        assert_eq!(v["points"][1]["freq_hz"], 20.0);
        assert_eq!(v["points_received"], 2);
        let t = line(&Message::Sweep(&h, &p), false);
        assert!(t.ends_with(" freq_hz=10..20"), "{t}");
    }
}
