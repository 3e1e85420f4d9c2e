//! `fleet watch` on a real terminal (tmux, 120×40, its own server killed on drop) against a
//! router and `fleet simulate` with three synthetic hubs, hub 1's bolt 4 loosened: the hubs
//! table lists all three alive with their worst light, the alarm pane shows the light alarms
//! as they come, ↓ selects a hub and its bolts are shown, the hubs turn `gone` when the
//! simulator stops, and q leaves a clean terminal with exit status 0.

mod common;

use std::time::Duration;

use common::tmux::Tmux;
use common::*;

const LONG: Duration = Duration::from_secs(60);

fn row<'a>(screen: &'a str, hub: &str) -> Option<&'a str> {
    screen
        .lines()
        .find(|l| l.contains(hub) && !l.contains("bolts of"))
}

#[test]
fn watch_shows_hubs_bolts_alarms_gone_hubs_and_q_restores_the_terminal() {
    let p = TestPrefix::new();
    let port = free_port();
    let ep = format!("tcp/127.0.0.1:{port}");
    let _router = spawn_hubwatch("router", &p.prefix, &["fleet", "router", "--listen", &ep]);
    assert!(
        wait_until(LONG, || std::net::TcpStream::connect(("127.0.0.1", port))
            .is_ok()),
        "the router never listened on {ep}"
    );
    let mut sim = spawn_hubwatch(
        "simulate",
        &p.prefix,
        &[
            "fleet",
            "simulate",
            "--hubs",
            "3",
            "--site",
            "w",
            "--loosen",
            "1:4:1",
            "--connect",
            &ep,
        ],
    );
    let cmd = format!(
        "env HUBWATCH_PREFIX={} {} fleet watch --connect {ep}",
        p.prefix,
        env!("CARGO_BIN_EXE_hubwatch")
    );
    let t = Tmux::new(&p.prefix, 120, 40, &cmd);

    // Every hub alive; hub 1 red (bolt 4 went yellow, then red) with its alarms in the pane.
    let (ok, screen) = t.wait(LONG, |s| {
        s.contains("3 hubs, 3 alive")
            && row(s, "w/syn-000").is_some_and(|r| r.contains("alive") && r.contains("green"))
            && row(s, "w/syn-001").is_some_and(|r| r.contains("alive") && r.contains("red"))
            && s.contains("alarm w/syn-001 #")
            && s.contains("light subject 4 value 3")
    });
    assert!(
        ok,
        "the hubs, the red light and its alarm never showed:\n{screen}"
    );
    assert!(screen.contains("bolts of w/syn-000"), "{screen}");

    // ↓ selects hub 1: its bolts, bolt 4 red.
    t.keys("Down");
    let (ok, screen) = t.wait(LONG, |s| {
        s.contains("bolts of w/syn-001")
            && s.lines().any(|l| l.contains("bolt 4") && l.contains("red"))
    });
    assert!(ok, "selecting hub 1 did not show its bolts:\n{screen}");

    // The simulator stops: its liveliness tokens go, the hubs are gone.
    sim.signal(libc::SIGINT);
    assert!(
        sim.wait_timeout(LONG).is_some(),
        "the simulator did not stop"
    );
    let (ok, screen) = t.wait(LONG, |s| {
        s.contains("3 hubs, 0 alive")
            && ["w/syn-000", "w/syn-001", "w/syn-002"]
                .iter()
                .all(|h| row(s, h).is_some_and(|r| r.contains("gone")))
    });
    assert!(ok, "the hubs were never reported gone:\n{screen}");

    // q: exit 0 and the alternate screen is left (no table on the terminal any more).
    t.keys("q");
    let (ok, screen) = t.wait(LONG, |s| s.contains("HUBWATCH-EXIT="));
    assert!(ok, "q did not end fleet watch:\n{screen}");
    assert!(screen.contains("HUBWATCH-EXIT=0"), "{screen}");
    assert!(
        !screen.contains("bolts of") && !screen.contains('│'),
        "the screen was not restored:\n{screen}"
    );
}
