//! The terminal dashboard under tmux (a real terminal of a given size): `hubwatch up` at
//! 160×50 and 80×24 through bolt 4 going red, a classifier that exits at once, a resize, `q`
//! leaving a clean terminal; `hubwatch top` on a running set; `hubwatch logs`. Every test has
//! its own tmux server (`-L`), killed on drop, and its own prefix.

mod common;

use std::process::Command;
use std::sync::Mutex;
use std::time::Duration;

use common::tmux::Tmux;
use common::{Scratch, TestPrefix, run_hubwatch, spawn_hubwatch, test_state_home, wait_until};

static SERIAL: Mutex<()> = Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// Bolt 4 loosened at 2 s; a blocking estimator (the tests want no core of their own).
const SCENARIO: &str = r#"
[stream]
sweep_period_s = 0.3
[sim.bolts]
duration_s = 60.0
[[sim.bolts.events]]
bolt_id = 4
t_start_s = 2.0
ramp_s = 0.5
torque_ftlb = 0.0
[process.estimator]
command = "hubwatch-estimator"
after = ["sensor-sim"]
provides = ["hubwatch/tip"]
wait = "block"
"#;

/// The shell command running `hubwatch ARGS` under the test's prefix and state directory.
fn shell(p: &TestPrefix, args: &[&str]) -> String {
    format!(
        "env HUBWATCH_PREFIX={} XDG_STATE_HOME={} {} {}",
        p.prefix,
        test_state_home().display(),
        env!("CARGO_BIN_EXE_hubwatch"),
        args.join(" ")
    )
}

fn bolt_line(screen: &str, id: u32) -> Option<&str> {
    let tag = format!("● {id:>3} ");
    screen.lines().find(|l| l.contains(&tag))
}

fn summary(s: &Scratch) -> serde_json::Value {
    let text = std::fs::read_to_string(s.path("sum.json")).expect("summary written");
    serde_json::from_str(&text).unwrap()
}

#[test]
fn up_shows_bolt_4_going_red_survives_a_resize_and_q_leaves_a_clean_terminal() {
    let _g = serial();
    let p = TestPrefix::new();
    let s = Scratch::new(&p);
    let cfg = s.write("cfg.toml", SCENARIO);
    let sum = s.path("sum.json");
    let up = shell(
        &p,
        &[
            "up",
            "--config",
            cfg.to_str().unwrap(),
            "--summary-json",
            sum.to_str().unwrap(),
            "--duration",
            "90",
        ],
    );
    let t = Tmux::new(&p.prefix, 160, 50, &up);
    let (ok, screen) = t.wait(Duration::from_secs(40), |sc| {
        bolt_line(sc, 4).is_some_and(|l| l.contains("RED"))
    });
    assert!(ok, "bolt 4 never red on the dashboard:\n{screen}");
    assert!(bolt_line(&screen, 4).unwrap().contains("loose"), "{screen}");
    assert!(
        bolt_line(&screen, 1).is_some_and(|l| l.contains("GREEN")),
        "{screen}"
    );
    // The classifier's own line about the change, in the log pane.
    let (ok, screen) = t.wait(Duration::from_secs(10), |sc| {
        sc.lines()
            .any(|l| l.contains("classifier") && l.contains("bolt 4") && l.contains("→ red"))
    });
    assert!(ok, "no red line in the log pane:\n{screen}");
    for col in [
        "process",
        "state",
        "rx Hz",
        "drops",
        "latency of",
        "p99 all",
        "CPU %",
    ] {
        assert!(screen.contains(col), "no column {col}:\n{screen}");
    }
    // Smaller: every pane still there, no line past the edge, nothing left of the wide frame.
    t.resize(80, 24);
    let (ok, screen) = t.wait(Duration::from_secs(10), |sc| {
        sc.contains("lat of") && bolt_line(sc, 4).is_some_and(|l| l.contains("RED"))
    });
    assert!(ok, "no 80x24 frame after the resize:\n{screen}");
    assert!(screen.lines().all(|l| l.chars().count() <= 80), "{screen}");
    assert!(
        !screen.contains("latency of") && screen.contains("q quit"),
        "{screen}"
    );
    assert!(
        screen.contains("estimator") && screen.contains("tip, last 10 s"),
        "{screen}"
    );
    t.keys("q");
    let (ok, screen) = t.wait(Duration::from_secs(20), |sc| sc.contains("HUBWATCH-EXIT="));
    assert!(ok, "up did not stop on q:\n{screen}");
    assert!(screen.contains("HUBWATCH-EXIT=0"), "{screen}");
    // The alternate screen is gone: no box drawing left, the summary printed plainly.
    assert!(!screen.contains('┌') && !screen.contains('●'), "{screen}");
    assert!(screen.contains("  logs: "), "{screen}");
    // The change is in the classifier's log file too.
    let sum = summary(&s);
    assert_eq!(sum["stopped_because"], "quit", "{sum}");
    let dir = std::path::PathBuf::from(sum["log_dir"].as_str().expect("log_dir"));
    let log = std::fs::read_to_string(dir.join("classifier.log")).unwrap();
    assert!(
        log.lines()
            .any(|l| l.contains(" err ") && l.contains("bolt 4") && l.contains("→ red")),
        "{log}"
    );
    let _ = std::fs::remove_dir_all(dir);
}

/// A classifier that fails at once: every bolt "no data" (never green), the crash line in the
/// log pane, in `hubwatch logs classifier` and in the summary.
#[test]
fn a_classifier_that_exits_at_once_leaves_the_bolts_without_data() {
    let _g = serial();
    let p = TestPrefix::new();
    let s = Scratch::new(&p);
    let cfg = format!(
        "{SCENARIO}\n[supervisor]\nbackoff_initial_s = 2.0\nmax_restarts = 50\n[process.classifier]\ncommand = \"sh\"\nafter = [\"sensor-sim\"]\nprovides = [\"hubwatch/bolts\"]\nargs = [\"-c\", \"echo 'classifier: fatal: no calibration here' >&2; exit 3\"]\n"
    );
    let cfg = s.write("cfg.toml", &cfg);
    let sum = s.path("sum.json");
    let up = shell(
        &p,
        &[
            "up",
            "--config",
            cfg.to_str().unwrap(),
            "--summary-json",
            sum.to_str().unwrap(),
            "--duration",
            "90",
        ],
    );
    let t = Tmux::new(&p.prefix, 80, 24, &up);
    let (ok, screen) = t.wait(Duration::from_secs(30), |sc| {
        sc.contains("fatal: no calibration here") && sc.contains("estimator")
    });
    assert!(ok, "no crash line in the log pane:\n{screen}");
    for id in [1, 4, 6, 9, 12, 14] {
        let l = bolt_line(&screen, id).unwrap_or_else(|| panic!("no bolt {id}:\n{screen}"));
        assert!(l.contains("no data"), "bolt {id}: {l}\n{screen}");
    }
    assert!(!screen.contains("GREEN"), "{screen}");
    t.keys("q");
    let (ok, screen) = t.wait(Duration::from_secs(20), |sc| sc.contains("HUBWATCH-EXIT="));
    assert!(ok, "up did not stop on q:\n{screen}");
    let sum = summary(&s);
    let c = sum["processes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "classifier")
        .unwrap();
    assert_eq!(c["last_exit"], "exit 3", "{c}");
    assert_eq!(
        c["last_stderr"], "classifier: fatal: no calibration here",
        "{c}"
    );
    let (ok, out, err) = run_hubwatch(&p.prefix, &["logs", "classifier"]);
    assert!(ok, "{err}");
    assert!(
        out.lines()
            .any(|l| l.ends_with(" err classifier: fatal: no calibration here")),
        "{out}"
    );
    assert!(out.contains("process classifier ended (exit 3)"), "{out}");
    let (ok, out, _) = run_hubwatch(&p.prefix, &["logs", "--tail", "1", "estimator"]);
    assert!(ok && out.lines().count() == 1, "{out}");
    let (ok, _, err) = run_hubwatch(&p.prefix, &["logs", "nosuch"]);
    assert!(!ok && err.contains("no log of process nosuch"), "{err}");
    let _ = std::fs::remove_dir_all(sum["log_dir"].as_str().unwrap());
}

/// `hubwatch top` on a set that `up --plain` runs: the same panes, from outside.
#[test]
fn top_attaches_to_a_running_set() {
    let _g = serial();
    let p = TestPrefix::new();
    let s = Scratch::new(&p);
    let cfg = s.write("cfg.toml", SCENARIO);
    let cfg = cfg.to_str().unwrap();
    let sum = s.path("sum.json");
    let set = spawn_hubwatch(
        "up",
        &p.prefix,
        &[
            "up",
            "--plain",
            "--config",
            cfg,
            "--summary-json",
            sum.to_str().unwrap(),
            "--duration",
            "90",
        ],
    );
    let mut frame = String::new();
    let attached = wait_until(Duration::from_secs(30), || {
        let (ok, out, _) = run_hubwatch(
            &p.prefix,
            &["top", "--config", cfg, "--once", "100x30", "--seconds", "1"],
        );
        frame = out;
        ok && frame.contains("estimator")
            && bolt_line(&frame, 1).is_some_and(|l| l.contains("GREEN"))
    });
    assert!(attached, "top --once never showed the set:\n{frame}");
    assert!(
        frame.lines().count() == 30 && frame.lines().all(|l| l.chars().count() <= 100),
        "{frame}"
    );
    assert!(frame.contains("following the logs in"), "{frame}");
    let top = shell(&p, &["top", "--config", cfg]);
    let t = Tmux::new(&format!("{}top", p.prefix), 120, 40, &top);
    let (ok, screen) = t.wait(Duration::from_secs(20), |sc| {
        sc.contains("hubwatch top") && sc.contains("sensor-sim") && sc.contains("running")
    });
    assert!(ok, "top shows no running set:\n{screen}");
    t.keys("q");
    let (ok, screen) = t.wait(Duration::from_secs(10), |sc| sc.contains("HUBWATCH-EXIT=0"));
    assert!(ok && !screen.contains('┌'), "{screen}");
    set.signal(libc::SIGINT);
    let (status, _, err) = set.finish(Duration::from_secs(20));
    assert!(status.is_some_and(|s| s.success()), "{err}");
    if let Some(d) = summary(&s)["log_dir"].as_str() {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// The pid of the `hubwatch` child of the pane's shell (`up` itself), read from /proc.
fn up_pid(t: &Tmux) -> Option<i32> {
    let o = Command::new("tmux")
        .args([
            "-L",
            &t.sock,
            "display-message",
            "-p",
            "-t",
            "t",
            "#{pane_pid}",
        ])
        .output()
        .ok()?;
    let shell: i32 = String::from_utf8_lossy(&o.stdout).trim().parse().ok()?;
    let tasks = std::fs::read_dir(format!("/proc/{shell}/task")).ok()?;
    for task in tasks.flatten() {
        let kids = std::fs::read_to_string(task.path().join("children")).unwrap_or_default();
        for pid in kids
            .split_whitespace()
            .filter_map(|k| k.parse::<i32>().ok())
        {
            let comm = std::fs::read_to_string(format!("/proc/{pid}/comm")).unwrap_or_default();
            if comm.trim() == "hubwatch" {
                return Some(pid);
            }
        }
    }
    None
}

/// A tmux format variable of the pane (`alternate_on`, `cursor_flag`).
fn pane_flag(t: &Tmux, var: &str) -> String {
    let o = Command::new("tmux")
        .args([
            "-L",
            &t.sock,
            "display-message",
            "-p",
            "-t",
            "t",
            &format!("#{{{var}}}"),
        ])
        .output()
        .expect("tmux display-message");
    String::from_utf8_lossy(&o.stdout).trim().to_string()
}

/// `up` with the dashboard on a terminal, stopped by SIGTERM or SIGHUP from outside: the
/// terminal is given back (alternate screen left, cursor shown, cooked mode: `stty -a` run in
/// the pane right after reports `icanon` and `echo`), the summary is printed, and a shell
/// prompt comes up.
#[test]
fn a_signal_to_up_gives_the_terminal_back() {
    let _g = serial();
    for sig in [libc::SIGTERM, libc::SIGHUP] {
        let p = TestPrefix::new();
        let s = Scratch::new(&p);
        let cfg = s.write("cfg.toml", SCENARIO);
        let up = shell(
            &p,
            &["up", "--config", cfg.to_str().unwrap(), "--duration", "90"],
        );
        let script = format!(
            "{up}; echo HUBWATCH-EXIT=$?; stty -a | tr ' ;' '\\n\\n' | grep -xE -- '-?(icanon|echo)' | tr '\\n' ' '; echo; PS1='shell-prompt$ ' exec sh -i"
        );
        let t = Tmux::new(&format!("{}sig", p.prefix), 100, 30, &script);
        let (ok, screen) = t.wait(Duration::from_secs(40), |sc| {
            sc.contains("estimator") && sc.contains("q quit")
        });
        assert!(ok, "no dashboard:\n{screen}");
        assert_eq!(
            pane_flag(&t, "alternate_on"),
            "1",
            "the dashboard is on the alternate screen"
        );
        let pid = up_pid(&t).expect("the pid of hubwatch up in the pane");
        // SAFETY: kill(2) on the pid of the `hubwatch up` this test started in its pane.
        unsafe {
            libc::kill(pid, sig);
        }
        let (ok, screen) = t.wait(Duration::from_secs(30), |sc| sc.contains("shell-prompt$"));
        assert!(ok, "no shell prompt after signal {sig}:\n{screen}");
        let modes = screen
            .lines()
            .skip_while(|l| !l.contains("HUBWATCH-EXIT="))
            .nth(1)
            .unwrap_or_default()
            .to_string();
        let words: Vec<&str> = modes.split_whitespace().collect();
        assert_eq!(
            words,
            ["icanon", "echo"],
            "stty after signal {sig}: {modes:?}\n{screen}"
        );
        assert!(!screen.contains('┌') && !screen.contains('●'), "{screen}");
        assert!(
            screen.contains("  logs: "),
            "no summary after signal {sig}:\n{screen}"
        );
        assert_eq!(
            pane_flag(&t, "alternate_on"),
            "0",
            "signal {sig}: still on the alternate screen"
        );
        assert_eq!(
            pane_flag(&t, "cursor_flag"),
            "1",
            "signal {sig}: cursor hidden"
        );
        drop(t);
        let _ = std::fs::remove_dir_all(test_state_home().join("hubwatch").join(&p.prefix));
    }
}
