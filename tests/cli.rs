//! The `hubwatch` command as a user runs it: generated docs, config errors, exit codes.

use std::process::Command;

fn run(args: &[&str]) -> (bool, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_hubwatch"))
        .args(args)
        .env_remove("HUBWATCH_CONFIG")
        .env_remove("HUBWATCH_PREFIX")
        .output()
        .expect("run hubwatch");
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn docs_contract_md_is_generated_from_the_code() {
    let (ok, out, err) = run(&["contract", "--markdown"]);
    assert!(ok, "{err}");
    let committed =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/contract.md")).unwrap();
    assert!(
        committed == out,
        "docs/contract.md is stale: regenerate with `cargo run -- contract --markdown > docs/contract.md`"
    );
}

#[test]
fn contract_json_lists_every_service_with_its_type() {
    let (ok, out, err) = run(&["contract", "--json"]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let names: Vec<&str> = v["services"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "hubwatch/accel/<sensor>",
            "hubwatch/impedance/<bolt>",
            "hubwatch/tip",
            "hubwatch/bolts",
            "hubwatch/truth/tip",
            "hubwatch/truth/bolts",
            "hubwatch/stats"
        ]
    );
    assert_eq!(
        v["services"][0]["payload"]["type_name"],
        "hubwatch.AccelSample.v1"
    );
    assert_eq!(v["iceoryx2_version"], "0.10.0");
}

fn check_file(text: &str) -> (bool, String) {
    let dir = std::env::temp_dir().join(format!(
        "hubwatch-cli-{}-{}",
        std::process::id(),
        text.len()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("cfg.toml");
    std::fs::write(&f, text).unwrap();
    let (ok, out, err) = run(&["config", "check", f.to_str().unwrap()]);
    let _ = std::fs::remove_dir_all(&dir);
    (ok, format!("{out}{err}"))
}

#[test]
fn config_check_names_the_bad_key() {
    let (ok, msg) = check_file("[stream]\naccel_rate = 5\n");
    assert!(
        !ok && msg.contains("unknown field `accel_rate`") && msg.contains("line 2"),
        "{msg}"
    );
    let (ok, msg) = check_file("[stream]\naccel_rate_hz = \"fast\"\n");
    assert!(!ok && msg.contains("accel_rate_hz"), "{msg}");
    let (ok, msg) = check_file("[stream]\naccel_rate_hz = 0.5\n");
    assert!(
        !ok && msg.contains("stream.accel_rate_hz = 0.5 is out of range"),
        "{msg}"
    );
    let (ok, msg) = check_file("[stream]\naccel_rate_hz = 2000.0\n");
    assert!(ok, "{msg}");
}

#[test]
fn config_show_prints_a_config_that_checks() {
    let (ok, out, err) = run(&["config", "show"]);
    assert!(ok, "{err}");
    assert!(out.contains("accel_rate_hz = 10000.0"));
    let (ok, msg) = check_file(&out);
    assert!(ok, "{msg}");
}

#[test]
fn missing_file_is_named() {
    let (ok, _, err) = run(&["config", "check", "/nonexistent/hubwatch.toml"]);
    assert!(!ok && err.contains("/nonexistent/hubwatch.toml"), "{err}");
}

/// Shell completions (clap_complete) and the man page (clap_mangen) name the subcommands.
#[test]
fn completions_and_the_man_page_cover_the_subcommands() {
    for shell in ["bash", "zsh", "fish"] {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_hubwatch"))
            .args(["completions", shell])
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "{shell}");
        for sub in ["up", "top", "logs", "status"] {
            assert!(text.contains(sub), "{shell} completion lacks {sub}");
        }
    }
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_hubwatch"))
        .arg("man")
        .output()
        .unwrap();
    let man = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && man.contains(".TH hubwatch"), "{man}");
    assert!(man.contains("hubwatch\\-top"), "{man}");
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_hubwatch"))
        .args(["up", "--duration", "ten"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        !bad.status.success() && err.contains("`ten`: not a duration"),
        "{err}"
    );
}
