//! Property test of the one validation path: any TOML-ish text built from the configuration's
//! own sections and keys with hostile values (NaN, ±inf, ±1e308, huge counts, wrong types,
//! broken syntax) never panics, and every refusal names a position (`line N` / `file:N:`) or
//! a dotted key.

use hubwatch::config::Config;
use proptest::prelude::*;

const SECTIONS: &[&str] = &[
    "[stream]",
    "[tip]",
    "[hub]",
    "[sim.tip]",
    "[sim.bolts]",
    "[[sim.bolts.events]]",
    "[sim.bolts.washer.sweep]",
    "[bolts]",
    "[bolts.classifier]",
    "[bolts.classifier.thresholds]",
    "[supervisor]",
    "[process.estimator]",
    "[process.x]",
    "[global]",
    "[stream",
];

const KEYS: &[&str] = &[
    "accel_rate_hz",
    "buffer_s",
    "sweep_period_s",
    "stale_after_s",
    "force_psd_n2_per_hz",
    "accel_noise_mps2_per_rthz",
    "model_error_ratio",
    "bolt_ids",
    "truth_elements",
    "seconds",
    "rms_window_s",
    "duration_s",
    "initial_torque_ftlb",
    "bolt_id",
    "t_start_s",
    "ramp_s",
    "torque_ftlb",
    "n_points",
    "f_start_hz",
    "f_stop_hz",
    "excitation_v",
    "calibration_file",
    "hysteresis_sweeps",
    "red_below_ftlb",
    "green_above_ftlb",
    "hung_after_s",
    "max_restarts",
    "command",
    "after",
    "cpu",
    "prefix",
    "no_such_key",
];

const VALUES: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "0",
    "0.0",
    "-1",
    "-1.0",
    "100000",
    "18446744073709551615",
    "4096",
    "\"x\"",
    "\"\"",
    "\"/nonexistent\"",
    "[1, 2]",
    "[\"x\"]",
    "[]",
    "true",
    "{ a = 1 }",
    "25.0",
    "0.5",
    "= =",
];

/// Keys in the section they belong to: these reach the range checks and the builders.
const PLACED: &[(&str, &str)] = &[
    ("[stream]", "accel_rate_hz"),
    ("[stream]", "sweep_period_s"),
    ("[stream]", "stale_after_s"),
    ("[tip]", "force_psd_n2_per_hz"),
    ("[tip]", "accel_noise_mps2_per_rthz"),
    ("[tip]", "model_error_ratio"),
    ("[hub]", "bolt_ids"),
    ("[sim.tip]", "truth_elements"),
    ("[sim.tip]", "seconds"),
    ("[sim.tip]", "rms_window_s"),
    ("[sim.bolts]", "duration_s"),
    ("[sim.bolts]", "initial_torque_ftlb"),
    ("[sim.bolts.washer.sweep]", "n_points"),
    ("[sim.bolts.washer.sweep]", "f_start_hz"),
    ("[sim.bolts.washer.sweep]", "excitation_v"),
    ("[bolts.classifier.thresholds]", "red_below_ftlb"),
    ("[bolts.classifier.thresholds]", "green_above_ftlb"),
    ("[supervisor]", "hung_after_s"),
    ("[supervisor]", "max_restarts"),
];

fn placed() -> impl Strategy<Value = String> {
    prop::collection::vec(
        (prop::sample::select(PLACED), prop::sample::select(VALUES)),
        1..4,
    )
    .prop_map(|kv| {
        kv.iter()
            .map(|((sec, k), v)| format!("{sec}\n{k} = {v}\n"))
            .collect()
    })
}

fn line() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(SECTIONS).prop_map(str::to_string),
        (prop::sample::select(KEYS), prop::sample::select(VALUES))
            .prop_map(|(k, v)| format!("{k} = {v}")),
    ]
}

fn names_a_place(e: &str) -> bool {
    let rest = e.strip_prefix("p.toml").unwrap_or(e);
    rest.contains("line ")
        || rest.starts_with(':') && rest[1..].starts_with(|c: char| c.is_ascii_digit())
        || rest.split_whitespace().take(2).any(|w| w.contains('.'))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn hostile_configs_never_panic_and_refusals_name_a_place(
        lines in prop::collection::vec(line(), 0..12)
    ) {
        let text = lines.join("\n");
        if let Err(e) = Config::from_toml_str(&text, "p.toml") {
            let e = e.to_string();
            prop_assert!(e.starts_with("p.toml"), "{e}");
            prop_assert!(names_a_place(&e), "no line or key in: {e}\n--- text\n{text}");
        }
    }

    #[test]
    fn hostile_values_on_placed_keys_are_refused_by_key_and_line_or_build(text in placed()) {
        // Through the whole path `config check` runs (validation, then every builder).
        match Config::runnable_from_toml_str(&text, "p.toml") {
            Ok(c) => prop_assert!(c.stream.accel_rate_hz.is_finite()),
            Err(e) => {
                let e = e.to_string();
                prop_assert!(e.starts_with("p.toml"), "{e}");
                prop_assert!(names_a_place(&e), "no line or key in: {e}\n--- text\n{text}");
            }
        }
    }
}
