//! The fleet over Zenoh TLS with mutual authentication and access control, end to end with the
//! real binaries. Certificates are generated here with `rcgen` (a CA, the router, a fleet
//! client, a hub, and a rogue CA). The router listens on `tls/` with `--acl` from
//! `hubwatch fleet acl`. A real process set's gateway joins through its `[fleet]` TLS keys.
//! Asserted: a client without a certificate, one signed by another CA,
//! and a plain-TCP client are refused with a clear error; a hub publishing under its own key
//! (`syn-000`, whose certificate names it) is seen — lights, summaries, health, alarms, raw
//! queries — while what the same session publishes under another hub's key (`syn-001`) never
//! reaches the fleet; a client whose common name the ACL does not list sees nothing.

mod common;

use std::time::Duration;

use common::*;
use rcgen::{BasicConstraints, CertificateParams, DnType, IsCa, Issuer, KeyPair, KeyUsagePurpose};
use serde_json::Value;

const LONG: Duration = Duration::from_secs(90);

struct Ca {
    issuer: Issuer<'static, KeyPair>,
    pem: String,
}

fn ca(name: &str) -> Ca {
    let mut p = CertificateParams::new(Vec::<String>::new()).unwrap();
    p.distinguished_name.push(DnType::CommonName, name);
    p.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    p.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
    let key = KeyPair::generate().unwrap();
    let cert = p.self_signed(&key).unwrap();
    Ca {
        pem: cert.pem(),
        issuer: Issuer::new(p, key),
    }
}

/// A leaf certificate with common name `cn` signed by `ca`, written as `<file>.pem` and
/// `<file>.key`; returns their paths.
fn leaf(sc: &Scratch, ca: &Ca, cn: &str, file: &str) -> (String, String) {
    let mut p =
        CertificateParams::new(vec!["localhost".to_string(), "127.0.0.1".to_string()]).unwrap();
    p.distinguished_name.push(DnType::CommonName, cn);
    let key = KeyPair::generate().unwrap();
    let cert = p.signed_by(&key, &ca.issuer).unwrap();
    let c = sc.write(&format!("{file}.pem"), &cert.pem());
    let k = sc.write(&format!("{file}.key"), &key.serialize_pem());
    (c.display().to_string(), k.display().to_string())
}

fn status(prefix: &str, args: &[&str]) -> Result<Value, String> {
    let mut a = vec!["fleet", "status", "--json", "--wait", "1.5"];
    a.extend_from_slice(args);
    let (ok, out, err) = run_hubwatch(prefix, &a);
    if !ok {
        return Err(err);
    }
    serde_json::from_str(&out).map_err(|e| format!("{e}: {out}"))
}

#[test]
fn mutual_tls_refuses_strangers_and_the_acl_keeps_hubs_to_their_own_keys() {
    let p = TestPrefix::new();
    let sc = Scratch::new(&p);
    let site_ca = ca("hubwatch test site CA");
    let ca_pem = sc.write("ca.pem", &site_ca.pem).display().to_string();
    let (router_c, router_k) = leaf(&sc, &site_ca, "router", "router");
    let (fleet_c, fleet_k) = leaf(&sc, &site_ca, "fleet", "fleet");
    let (hub_c, hub_k) = leaf(&sc, &site_ca, "syn-000.tls", "hub");
    let (other_c, other_k) = leaf(&sc, &site_ca, "intruder", "intruder");
    let (real_c, real_k) = leaf(&sc, &site_ca, "real.tls", "real");
    let rogue = ca("rogue CA");
    let (rogue_c, rogue_k) = leaf(&sc, &rogue, "fleet", "rogue");

    // The ACL as `fleet acl` writes it: hub syn-000 of site tls, the client `fleet`.
    let (ok, acl, err) = run_hubwatch(
        &p.prefix,
        &[
            "fleet",
            "acl",
            "--site",
            "tls",
            "--hubs",
            "syn-000,real",
            "--clients",
            "fleet",
        ],
    );
    assert!(ok, "fleet acl: {err}");
    let acl_path = sc.write("acl.json5", &acl).display().to_string();

    let port = free_port();
    let ep = format!("tls/127.0.0.1:{port}");
    let _router = spawn_hubwatch(
        "router",
        &p.prefix,
        &[
            "fleet",
            "router",
            "--listen",
            &ep,
            "--tls-ca",
            &ca_pem,
            "--tls-cert",
            &router_c,
            "--tls-key",
            &router_k,
            "--acl",
            &acl_path,
        ],
    );
    assert!(
        wait_until(LONG, || std::net::TcpStream::connect(("127.0.0.1", port))
            .is_ok()),
        "the TLS router never listened on {ep}"
    );

    // 1. Strangers are refused, and told why.
    let e = status(&p.prefix, &["--connect", &ep, "--tls-ca", &ca_pem]).unwrap_err();
    eprintln!("without a certificate: {e}");
    assert!(
        e.contains("opening a zenoh client session (tls/127.0.0.1:")
            && e.contains("no client certificate given"),
        "a client without a certificate: {e}"
    );
    let e = status(
        &p.prefix,
        &[
            "--connect",
            &ep,
            "--tls-ca",
            &ca_pem,
            "--tls-cert",
            &rogue_c,
            "--tls-key",
            &rogue_k,
        ],
    )
    .unwrap_err();
    eprintln!("another CA: {e}");
    assert!(
        e.contains("opening a zenoh client session"),
        "a certificate of another CA: {e}"
    );
    let tcp = format!("tcp/127.0.0.1:{port}");
    let e = status(&p.prefix, &["--connect", &tcp]).unwrap_err();
    assert!(
        e.contains("opening a zenoh client session"),
        "plain TCP: {e}"
    );
    let e = status(&p.prefix, &["--connect", &ep]).unwrap_err();
    assert!(e.contains("needs --tls-ca"), "no CA: {e}");

    // 2. A real process set whose gateway joins through `[fleet]` TLS keys, and one session
    // with hub syn-000's certificate that publishes as syn-000 and as syn-001.
    let set = sc.write(
        "set.toml",
        &format!(
            "[fleet]\nsite = \"tls\"\nhub = \"real\"\nconnect = [\"{ep}\"]\n\
             tls_root_ca = \"{ca_pem}\"\ntls_cert = \"{real_c}\"\ntls_key = \"{real_k}\"\n\n\
             [process.estimator]\ncommand = \"hubwatch-estimator\"\nafter = [\"sensor-sim\"]\n\
             provides = [\"hubwatch/tip\"]\nwait = \"block\"\n"
        ),
    );
    let _set = spawn_hubwatch(
        "set",
        &p.prefix,
        &["up", "--plain", "--config", set.to_str().unwrap()],
    );
    let _sim = spawn_hubwatch(
        "simulate",
        &p.prefix,
        &[
            "fleet",
            "simulate",
            "--hubs",
            "2",
            "--site",
            "tls",
            "--flap",
            "1",
            "--connect",
            &ep,
            "--tls-ca",
            &ca_pem,
            "--tls-cert",
            &hub_c,
            "--tls-key",
            &hub_k,
        ],
    );
    let fleet = [
        "--connect",
        &ep,
        "--tls-ca",
        &ca_pem,
        "--tls-cert",
        &fleet_c,
        "--tls-key",
        &fleet_k,
    ];
    let mut last = Value::Null;
    let seen = wait_until(LONG, || {
        let Ok(s) = status(&p.prefix, &fleet) else {
            return false;
        };
        last = s;
        let r = &last["hubs"]["tls/real"];
        let h = &last["hubs"]["tls/syn-000"];
        r["alive"] == true
            && r["processes"].as_object().is_some_and(|p| p.len() >= 4)
            && r["lights"].as_object().is_some_and(|l| l.len() == 6)
            && h["alive"] == true
            && h["lights"].as_object().is_some_and(|l| l.len() == 6)
            && h["processes"].as_object().is_some_and(|p| p.len() == 3)
            && h["tip"]["samples"].as_u64().is_some_and(|n| n > 0)
            && h["alarms_received"].as_u64().is_some_and(|n| n >= 2)
    });
    assert!(
        seen,
        "the real hub and syn-000 never showed up whole through TLS and the ACL: {last:#}"
    );
    // Everything syn-000 sent arrived, so syn-001's puts (same session, same rates) would have
    // too: its key is not the certificate's, and the router dropped every one.
    for _ in 0..2 {
        let s = status(&p.prefix, &fleet).expect("status");
        let hubs: Vec<&String> = s["hubs"].as_object().unwrap().keys().collect();
        assert_eq!(
            hubs,
            ["tls/real", "tls/syn-000"],
            "only the certificates' hubs: {s:#}"
        );
    }

    // 3. Raw data on demand: syn-000 answers, syn-001 is never reached.
    let out = sc.path("raw.mcap");
    let out_s = out.to_str().unwrap();
    let mut q = vec![
        "fleet",
        "query",
        "tls/syn-000",
        "--seconds",
        "0.5",
        "--out",
        out_s,
    ];
    q.extend_from_slice(&fleet);
    let (ok, said, err) = run_hubwatch(&p.prefix, &q);
    assert!(ok, "query of syn-000: {err}");
    assert!(said.contains("5000 samples"), "{said}");
    let mut q = vec![
        "fleet",
        "query",
        "tls/syn-001",
        "--seconds",
        "0.5",
        "--timeout",
        "2",
    ];
    q.extend_from_slice(&["--out", out_s]);
    q.extend_from_slice(&fleet);
    let (ok, _, err) = run_hubwatch(&p.prefix, &q);
    assert!(!ok && err.contains("no answer"), "query of syn-001: {err}");

    // 4. A client of the CA whose name the ACL does not list may not subscribe: it sees nothing.
    let s = status(
        &p.prefix,
        &[
            "--connect",
            &ep,
            "--tls-ca",
            &ca_pem,
            "--tls-cert",
            &other_c,
            "--tls-key",
            &other_k,
        ],
    )
    .expect("the intruder's session opens: the CA signed it");
    assert_eq!(s["hubs"], serde_json::json!({}), "{s:#}");
}
