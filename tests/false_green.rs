//! No false green, with the real binaries: a classifier that exits at once leaves every bolt
//! `no data` in the live view and in the summary (status 0 is "unknown" on the wire, never
//! green), and a classifier stopped past the bolts' staleness window leaves every bolt `stale`.

mod launcher_support;

use std::path::PathBuf;

use launcher_support::*;

fn up_args(p: &TestPrefix, s: &Scratch, extra: &str, args: &[&str]) -> (Launcher, PathBuf) {
    up_with(p, s, LIGHT, extra, args)
}

fn up_with(
    p: &TestPrefix,
    s: &Scratch,
    base: &str,
    extra: &str,
    args: &[&str],
) -> (Launcher, PathBuf) {
    up_on(p, s, &format!("{base}\n{extra}"), args)
}

fn bolts(sum: &serde_json::Value) -> &Vec<serde_json::Value> {
    sum["bolts"].as_array().expect("bolts in the summary")
}

#[test]
fn a_classifier_that_exits_at_once_shows_no_bolt_green_anywhere() {
    let _g = serial();
    let p = TestPrefix::new();
    let s = Scratch::new();
    // The classifier never runs; the simulator still publishes every bolt's true torque, so
    // the launcher has a view of each bolt with no status in it.
    let extra = r#"
[process.classifier]
command = "sh"
args = ["-c", "exit 3"]
after = ["sensor-sim"]
restart = "always"
[supervisor]
max_restarts = 100
backoff_max_s = 0.2
status_period_s = 0.5
"#;
    let (mut up, sum) = up_args(&p, &s, extra, &["--duration", "4"]);
    let st = up.wait(EVENT);
    assert!(st.is_some(), "up did not stop\n{}", up.dump());
    let j = summary(&sum);
    assert_eq!(j["stopped_because"], "duration", "{j}");
    let b = bolts(&j);
    assert_eq!(
        b.len(),
        6,
        "one entry per bolt of the hub (from the truth): {j}"
    );
    for bolt in b {
        assert_eq!(bolt["status"], "no data", "{bolt}");
        assert_eq!(bolt["readings"], 0, "{bolt}");
        assert!(bolt["age_s"].is_null(), "{bolt}");
        assert_eq!(bolt["transitions"], serde_json::json!([]), "{bolt}");
    }
    assert!(proc(&j, "classifier")["restarts"].as_u64().unwrap() >= 1);
    // The tip has its estimator: current at the end.
    assert_eq!(j["tip_state"], "current", "{j}");
    let out = up.stdout();
    assert!(!out.contains("GREEN"), "a light without data:\n{out}");
    assert!(
        out.lines().filter(|l| l.contains("NO DATA")).count() >= 6,
        "{out}"
    );
    assert_eq!(p.leftovers(), Vec::<String>::new());
}

#[test]
fn a_stopped_classifier_leaves_every_bolt_stale_not_green() {
    let _g = serial();
    let p = TestPrefix::new();
    let s = Scratch::new();
    // Long hung limit: the stopped classifier stays stopped. Sweeps every 0.25 s: stale after
    // 4 periods = 1 s (at least stale_after_s = 0.5 s).
    let light = LIGHT.replace("[stream]\n", "[stream]\nsweep_period_s = 0.25\n");
    assert_ne!(light, LIGHT);
    let extra = "[supervisor]\nhung_after_s = 600.0\nstatus_period_s = 0.2\n";
    let (mut up, sum) = up_with(&p, &s, &light, extra, &[]);
    // Every bolt green in one status block (each has had a reading) before the stop.
    assert!(
        wait_until(EVENT, || up
            .stdout()
            .split("hubwatch up: prefix")
            .any(|b| b.matches("GREEN").count() == 6)),
        "never all green\n{}",
        up.dump()
    );
    let clf = children_of(up.pid())
        .into_iter()
        .find(|k| comm(*k).as_deref() == Some("hubwatch-classi"))
        .expect("classifier runs");
    // SAFETY: kill(2) on the classifier, a child of our launcher.
    unsafe { libc::kill(clf, libc::SIGSTOP) };
    let before = up.stdout().len();
    assert!(
        up.wait_for_output("STALE", EVENT),
        "never stale\n{}",
        up.dump()
    );
    // Once stale, every later status block shows all six bolts stale and none green.
    assert!(
        wait_until(EVENT, || {
            let out = up.stdout();
            out[before..].matches("STALE").count() >= 12
        }),
        "{}",
        up.dump()
    );
    up.signal(libc::SIGINT);
    let st = up.wait(EVENT);
    // SAFETY: as above (the ladder has killed it by now; a stale pid gets ESRCH at worst).
    unsafe { libc::kill(clf, libc::SIGCONT) };
    assert!(st.is_some(), "{}", up.dump());
    let j = summary(&sum);
    for bolt in bolts(&j) {
        assert_eq!(bolt["status"], "stale", "{bolt}");
        let (age, limit) = (
            bolt["age_s"].as_f64().unwrap(),
            bolt["stale_after_s"].as_f64().unwrap(),
        );
        assert_eq!(limit, 1.0, "{bolt}");
        assert!(age > limit, "{bolt}");
        assert!(bolt["readings"].as_u64().unwrap() > 0, "{bolt}");
    }
    let out = up.stdout();
    let last_block = &out[out.rfind("hubwatch up: prefix").unwrap_or(0)..];
    assert!(!last_block.contains("GREEN"), "{last_block}");
    assert_eq!(p.leftovers(), Vec::<String>::new());
}
