//! The launcher against faults and hostile surroundings, with the real binaries: cleaning a
//! prefix next to running sets whose prefixes extend it, two `up` at once on one prefix, a
//! planted symbolic link in the runtime directory, a launcher killed with SIGKILL, a
//! SIGSTOPped estimator, exact final counts, and bad `--config` / `HUBWATCH_PREFIX`.

mod launcher_support;

use std::collections::BTreeSet;
use std::os::unix::fs::MetadataExt;
use std::path::Path;
use std::time::Duration;

use launcher_support::*;

/// Starts a light set with `extra` config and waits until it is ready.
fn start(
    p: &TestPrefix,
    s: &Scratch,
    extra: &str,
    args: &[&str],
) -> (Launcher, std::path::PathBuf) {
    let (mut up, sum) = up_on(p, s, &format!("{LIGHT}\n{extra}"), args);
    assert!(
        up.wait_for_output("hubwatch up: ready", EVENT),
        "set {} never ready\n{}",
        p.prefix,
        up.dump()
    );
    (up, sum)
}

/// Stops a set with SIGINT and returns its summary, asserting a clean exit.
fn stop(mut up: Launcher, sum: &Path) -> serde_json::Value {
    up.signal(libc::SIGINT);
    let st = up.wait(EVENT);
    assert!(
        st.is_some_and(|s| s.success()),
        "exit {st:?}\n{}",
        up.dump()
    );
    summary(sum)
}

fn run_cli(p: &TestPrefix, s: &Scratch, args: &[&str]) -> std::process::Output {
    hubwatch(p, s, args).output().expect("hubwatch runs")
}

#[test]
fn cleaning_a_prefix_never_touches_running_sets_whose_prefixes_extend_it() {
    let _g = serial();
    // Running: <base>site1x and <base>site_2_; cleaned: <base>site, <base>site_, <base>s, <base>.
    let a = TestPrefix::with_tail("site1x");
    let base = a.prefix.trim_end_matches("site1x").to_string();
    let b = TestPrefix {
        prefix: format!("{base}site_2_"),
    };
    let s = Scratch::new();
    let (up_a, sum_a) = start(&a, &s, "", &[]);
    let (up_b, sum_b) = start(&b, &s, "", &[]);
    let before_a: BTreeSet<String> = a.leftovers().into_iter().collect();
    let before_b: BTreeSet<String> = b.leftovers().into_iter().collect();
    assert!(before_a.len() > 20 && before_b.len() > 20, "{before_a:?}");
    // The exact naming recognises every file the running set made (nothing extends these
    // prefixes, so the crude starts_with scan must find the same files).
    for (p, before) in [(&a, &before_a), (&b, &before_b)] {
        let crude: BTreeSet<String> = p.starts_with_anywhere().into_iter().collect();
        let unrecognised: Vec<_> = crude
            .iter()
            .filter(|f| {
                !before.contains(*f) && !before.iter().any(|d| f.starts_with(&format!("{d}/")))
            })
            .collect();
        assert!(unrecognised.is_empty(), "{unrecognised:?}");
    }
    for shorter in ["site", "site_", "s", ""] {
        let q = TestPrefix {
            prefix: format!("{base}{shorter}"),
        };
        let o = run_cli(&q, &s, &["clean", "--prefix", &q.prefix]);
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "clean {}: {o:?}", q.prefix);
        assert!(
            out.contains("removed 0 dead node(s), 0 file(s)"),
            "clean {}: {out}",
            q.prefix
        );
        std::mem::forget(q); // its drop would clean the same prefix again
    }
    // A prefix ending in a digit cannot be told apart from longer ones: refused.
    let o = run_cli(&a, &s, &["clean", "--prefix", &format!("{base}site1")]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("ends with a digit"),
        "{o:?}"
    );
    // A whole set on the shorter prefix starts, cleans at start and at exit, and stops.
    let c = TestPrefix {
        prefix: format!("{base}site"),
    };
    let (up_c, sum_c) = start(&c, &s, "", &[]);
    let sc = stop(up_c, &sum_c);
    assert_eq!(sc["stopped_because"], "signal");
    let after_a: BTreeSet<String> = a.leftovers().into_iter().collect();
    let after_b: BTreeSet<String> = b.leftovers().into_iter().collect();
    assert!(
        before_a.is_subset(&after_a),
        "lost: {:?}",
        before_a.difference(&after_a)
    );
    assert!(
        before_b.is_subset(&after_b),
        "lost: {:?}",
        before_b.difference(&after_b)
    );
    // Both sets are still whole: status sees their processes, and they stop cleanly.
    for p in [&a, &b] {
        let o = run_cli(p, &s, &["status", "--seconds", "1"]);
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "status {}: {o:?}", p.prefix);
        for n in ["sensor-sim", "estimator", "classifier"] {
            assert!(out.contains(n), "status {} lacks {n}:\n{out}", p.prefix);
        }
    }
    for (up, sum) in [(up_a, sum_a), (up_b, sum_b)] {
        let j = stop(up, &sum);
        for n in ["sensor-sim", "estimator", "classifier"] {
            assert_eq!(proc(&j, n)["restarts"], 0, "{j}");
        }
    }
    assert_eq!(a.leftovers(), Vec::<String>::new());
    assert_eq!(b.leftovers(), Vec::<String>::new());
}

#[test]
fn two_ups_started_at_once_on_one_prefix_do_not_both_run() {
    let _g = serial();
    let p = TestPrefix::new();
    let s = Scratch::new();
    let cfg = s.file("cfg.toml", LIGHT);
    let args = ["up", "--plain", "--config", &cfg.display().to_string()];
    let mut one = Launcher::spawn(hubwatch(&p, &s, &args));
    let mut two = Launcher::spawn(hubwatch(&p, &s, &args));
    // Exactly one is refused, and it started nothing.
    let t0 = std::time::Instant::now();
    let (mut refused, mut runs) = loop {
        if one.wait(Duration::from_millis(20)).is_some() {
            break (one, two);
        }
        if two.wait(Duration::from_millis(20)).is_some() {
            break (two, one);
        }
        assert!(
            t0.elapsed() < EVENT,
            "both run:\n{}\n{}",
            one.dump(),
            two.dump()
        );
    };
    let st = refused.wait(EVENT);
    assert!(st.is_some_and(|s| !s.success()), "{}", refused.dump());
    let err = refused.stderr();
    assert!(
        err.contains(&format!(
            "prefix {} is in use by another `hubwatch up`",
            p.prefix
        )),
        "{err}"
    );
    assert!(!refused.stdout().contains("ready"), "{}", refused.dump());
    assert!(
        runs.wait_for_output("hubwatch up: ready", EVENT),
        "{}",
        runs.dump()
    );
    let kids = children_of(runs.pid());
    assert_eq!(kids.len(), 3, "{kids:?}");
    // One set only: one process of each kind runs on the machine for this launcher pair.
    let estimators = children_of(runs.pid())
        .into_iter()
        .filter(|k| comm(*k).as_deref() == Some("hubwatch-estima"))
        .count();
    assert_eq!(estimators, 1);
    runs.signal(libc::SIGINT);
    assert!(
        runs.wait(EVENT).is_some_and(|s| s.success()),
        "{}",
        runs.dump()
    );
    assert_eq!(p.leftovers(), Vec::<String>::new());
    assert_eq!(s.runtime_leftovers(), Vec::<String>::new());
}

#[test]
fn a_planted_symlink_or_foreign_runtime_directory_is_refused_before_anything_starts() {
    let p = TestPrefix::new();
    let s = Scratch::new();
    let evil = s.path().join("attacker");
    std::fs::create_dir(&evil).expect("attacker dir");
    // $XDG_RUNTIME_DIR/hubwatch planted as a link to the attacker's directory.
    std::os::unix::fs::symlink(&evil, s.runtime()).expect("symlink");
    let o = run_cli(&p, &s, &["up", "--duration", "5"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{o:?}");
    assert!(
        err.contains("is not private (it is a symbolic link)"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_dir(&evil).expect("list").count(),
        0,
        "wrote into the link"
    );
    assert_eq!(
        p.starts_with_anywhere(),
        Vec::<String>::new(),
        "started something"
    );
    // The same in the system temp dir (no XDG_RUNTIME_DIR): <TMPDIR>/hubwatch-<uid>.
    // SAFETY: geteuid(2) cannot fail.
    let uid = unsafe { libc::geteuid() };
    let tmp = s.path().join("tmp");
    std::fs::create_dir(&tmp).expect("tmp");
    std::os::unix::fs::symlink(&evil, tmp.join(format!("hubwatch-{uid}"))).expect("symlink");
    let o = hubwatch(&p, &s, &["up", "--duration", "5"])
        .env_remove("XDG_RUNTIME_DIR")
        .env("TMPDIR", &tmp)
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("symbolic link"),
        "{err}"
    );
    // A directory others may write to is refused too.
    std::fs::remove_file(s.runtime()).expect("unlink");
    std::fs::create_dir(s.runtime()).expect("dir");
    std::fs::set_permissions(
        s.runtime(),
        std::os::unix::fs::PermissionsExt::from_mode(0o777),
    )
    .expect("chmod");
    let o = run_cli(&p, &s, &["up", "--duration", "5"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("may write to it"),
        "{err}"
    );
    assert_eq!(std::fs::read_dir(&evil).expect("list").count(), 0);
}

#[test]
fn the_config_is_private_and_a_killed_launchers_run_dir_goes_at_the_next_start() {
    let _g = serial();
    let p = TestPrefix::new();
    let s = Scratch::new();
    let (mut up, _) = start(&p, &s, "", &[]);
    let kids = children_of(up.pid());
    let config = environ(kids[0], "HUBWATCH_CONFIG").expect("HUBWATCH_CONFIG");
    let config = Path::new(&config);
    let run_dir = config.parent().expect("run dir").to_path_buf();
    assert_eq!(run_dir.parent(), Some(s.runtime().as_path()), "{config:?}");
    let dir_meta = std::fs::symlink_metadata(&run_dir).expect("run dir");
    assert!(dir_meta.is_dir());
    assert_eq!(dir_meta.mode() & 0o777, 0o700);
    assert_eq!(
        std::fs::metadata(config).expect("config").mode() & 0o777,
        0o600
    );
    // kill -9: the children stop on their own (parent-death signal), the run dir stays.
    up.signal(libc::SIGKILL);
    assert!(up.wait(EVENT).is_some());
    assert!(
        wait_until(EVENT, || kids.iter().all(|k| !exists(*k))),
        "children live on"
    );
    assert!(run_dir.exists());
    drop(up);
    // The next launcher on the prefix removes it.
    let out = run_cli(
        &p,
        &s,
        &[
            "up",
            "--plain",
            "--duration",
            "1",
            "--config",
            &s.file("l.toml", LIGHT).display().to_string(),
        ],
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{out:?}");
    assert!(text.contains("1 stale run directory(ies)"), "{text}");
    assert!(!run_dir.exists());
    assert_eq!(s.runtime_leftovers(), Vec::<String>::new());
    assert_eq!(p.leftovers(), Vec::<String>::new());
}

/// The pid of the set's estimator.
fn estimator(up: &Launcher) -> i32 {
    children_of(up.pid())
        .into_iter()
        .find(|k| comm(*k).as_deref() == Some("hubwatch-estima"))
        .expect("estimator runs")
}

#[test]
fn status_shows_heartbeat_ages_and_does_not_omit_a_stopped_process() {
    let _g = serial();
    let p = TestPrefix::new();
    let s = Scratch::new();
    // Long hung limit: the launcher must not restart it while status looks.
    let (up, sum) = start(&p, &s, "[supervisor]\nhung_after_s = 600.0\n", &[]);
    let cfg = s
        .path()
        .join(format!("{}.toml", p.prefix))
        .display()
        .to_string();
    let o = run_cli(&p, &s, &["status", "--seconds", "1", "--config", &cfg]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && out.contains("beat age"), "{out}");
    let est = estimator(&up);
    // SAFETY: kill(2) on the estimator, a child of our launcher.
    unsafe { libc::kill(est, libc::SIGSTOP) };
    let o = run_cli(&p, &s, &["status", "--seconds", "1", "--config", &cfg]);
    // SAFETY: as above.
    unsafe { libc::kill(est, libc::SIGCONT) };
    let out = String::from_utf8_lossy(&o.stdout);
    let line = out
        .lines()
        .find(|l| l.trim_start().starts_with("estimator"))
        .unwrap_or_else(|| panic!("estimator omitted:\n{out}"));
    assert!(line.contains("no heartbeat while listening"), "{out}");
    for n in ["sensor-sim", "classifier"] {
        let l = out
            .lines()
            .find(|l| l.trim_start().starts_with(n))
            .unwrap_or_else(|| panic!("{n} omitted:\n{out}"));
        assert!(l.contains(" s "), "{n} has no heartbeat age: {l}");
    }
    let j = stop(up, &sum);
    assert_eq!(proc(&j, "estimator")["restarts"], 0);
}

#[test]
fn a_stopped_estimator_is_found_hung_killed_restarted_and_counted() {
    let _g = serial();
    let p = TestPrefix::new();
    let s = Scratch::new();
    let (mut up, sum) = start(&p, &s, "[supervisor]\nhung_after_s = 1.0\n", &[]);
    let est = estimator(&up);
    // SAFETY: kill(2) on the estimator, a child of our launcher.
    unsafe { libc::kill(est, libc::SIGSTOP) };
    assert!(
        up.wait_for_output("process estimator hung (no heartbeat for", EVENT),
        "{}",
        up.dump()
    );
    assert!(
        up.wait_for_output(
            "process estimator ended (killed by signal 9); restart 1",
            EVENT
        ),
        "{}",
        up.dump()
    );
    assert!(!exists(est) || comm(est).as_deref() != Some("hubwatch-estima"));
    // A new estimator runs and becomes ready again (its heartbeat comes).
    assert!(
        wait_until(EVENT, || children_of(up.pid())
            .into_iter()
            .any(|k| k != est && comm(k).as_deref() == Some("hubwatch-estima"))),
        "no new estimator\n{}",
        up.dump()
    );
    let j = stop(up, &sum);
    let e = proc(&j, "estimator");
    assert_eq!(e["restarts"], 1, "{e}");
    assert_eq!(e["hangs"], 1, "{e}");
    // The killed run ended without its final heartbeat: the summary says so.
    assert_eq!(e["counts_exact"], false, "{e}");
    assert_eq!(proc(&j, "sensor-sim")["hangs"], 0);
    assert_eq!(p.leftovers(), Vec::<String>::new());
}

#[test]
fn the_summary_counts_are_the_final_ones() {
    let _g = serial();
    let p = TestPrefix::new();
    let s = Scratch::new();
    let cfg = s.file(
        "cfg.toml",
        &format!("{LIGHT}\n[sim.bolts]\nsweep_period_s = 0.2\n"),
    );
    let sum = s.path().join("summary.json");
    let out = run_cli(
        &p,
        &s,
        &[
            "up",
            "--plain",
            "--duration",
            "3",
            "--config",
            &cfg.display().to_string(),
            "--summary-json",
            &sum.display().to_string(),
        ],
    );
    assert!(out.status.success(), "{out:?}");
    let j = summary(&sum);
    for n in ["sensor-sim", "estimator", "classifier"] {
        assert_eq!(proc(&j, n)["counts_exact"], true, "{n}: {j}");
    }
    // Independent counts: the launcher itself received every estimate and every bolt status;
    // the producers' final counts must equal them, not lag by a heartbeat (~100 ms of data).
    let est = proc(&j, "estimator");
    let estimates = j["tip_estimates"].as_u64().expect("tip_estimates");
    assert!(estimates > 500, "{j}");
    assert_eq!(est["published"].as_u64(), Some(estimates), "{est}");
    let statuses: u64 = j["bolts"]
        .as_array()
        .expect("bolts")
        .iter()
        .map(|b| b["readings"].as_u64().unwrap_or(0))
        .sum();
    assert_eq!(proc(&j, "classifier")["published"].as_u64(), Some(statuses));
    // Nothing can be received that was not published.
    let sim = proc(&j, "sensor-sim")["published"].as_u64().unwrap_or(0);
    let rx = est["received"].as_u64().unwrap_or(u64::MAX)
        + proc(&j, "classifier")["received"]
            .as_u64()
            .unwrap_or(u64::MAX);
    assert!(rx <= sim, "received {rx} > published {sim}");
}

#[test]
fn a_missing_config_is_reported_once_and_an_empty_prefix_variable_by_name() {
    let p = TestPrefix::new();
    let s = Scratch::new();
    let missing = s.path().join("nope.toml");
    let o = run_cli(&p, &s, &["up", "--config", &missing.display().to_string()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert_eq!(err.matches("No such file or directory").count(), 1, "{err}");
    assert!(err.contains(&missing.display().to_string()), "{err}");
    let o = hubwatch(&p, &s, &["up", "--duration", "1"])
        .env("HUBWATCH_PREFIX", "")
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("HUBWATCH_PREFIX") && !err.contains("global.prefix"),
        "{err}"
    );
    let o = run_cli(&p, &s, &["up", "--duration", "1", "--prefix", "site1"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("--prefix `site1`: it ends with a digit"),
        "{err}"
    );
    assert_eq!(s.runtime_leftovers(), Vec::<String>::new());
}
