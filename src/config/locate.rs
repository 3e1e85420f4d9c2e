//! Where a dotted key (`stream.accel_rate_hz`, `sim.bolts.events[2].ramp_s`,
//! `process.estimator.cpu`) is written in a user's TOML text: its line, so an error reads
//! `file:line: key ...`. A key the file does not set (its value is the embedded default's)
//! has no line.

use toml_edit::TableLike;

/// The 1-based line of the deepest part of `dotted` that `text` spells out, if any.
#[must_use]
pub fn key_line(text: &str, dotted: &str) -> Option<usize> {
    let doc = toml_edit::ImDocument::parse(text).ok()?;
    let mut cur: &dyn TableLike = doc.as_table();
    let mut found: Option<usize> = None;
    for seg in dotted.split('.') {
        let (name, index) = split_index(seg);
        let Some((key, next)) = cur.get_key_value(name) else {
            break;
        };
        found = key.span().map(|r| r.start).or(found);
        let next_table = match index {
            None => next.as_table_like(),
            Some(i) => match next.as_array_of_tables().and_then(|a| a.get(i)) {
                Some(t) => {
                    found = t.span().map(|r| r.start).or(found);
                    Some(t as &dyn TableLike)
                }
                None => None,
            },
        };
        match next_table {
            Some(t) => cur = t,
            None => break,
        }
    }
    found.map(|at| line_of(text, at))
}

/// `events[2]` → (`events`, Some(2)); `events` → (`events`, None).
fn split_index(seg: &str) -> (&str, Option<usize>) {
    match seg.strip_suffix(']').and_then(|s| s.split_once('[')) {
        Some((name, i)) => (name, i.parse().ok()),
        None => (seg, None),
    }
}

fn line_of(text: &str, byte: usize) -> usize {
    text.as_bytes()[..byte.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_tables_dotted_keys_inline_tables_and_arrays_of_tables() {
        let t = "[stream]\naccel_rate_hz = 5.0\n\n[process.a]\ncommand = \"x\"\ncpu = 999\n\
                 [[sim.bolts.events]]\nbolt_id = 4\n[[sim.bolts.events]]\nbolt_id = 9\n\
                 ramp_s = -1.0\n[tip]\nmismatch = { e_pct = 1.0 }\n";
        assert_eq!(key_line(t, "stream.accel_rate_hz"), Some(2));
        assert_eq!(key_line(t, "process.a.cpu"), Some(6));
        assert_eq!(key_line(t, "sim.bolts.events[1].ramp_s"), Some(11));
        assert_eq!(key_line(t, "sim.bolts.events[1].bolt_id"), Some(10));
        assert_eq!(key_line(t, "tip.mismatch.e_pct"), Some(13));
        // A key the file leaves out: the line of its deepest written table, or none.
        assert_eq!(key_line(t, "stream.buffer_s"), Some(1));
        assert_eq!(key_line(t, "hub.bolt_ids"), None);
        assert_eq!(key_line("not = [toml", "a"), None);
    }
}
