//! In-process transport tests: typed round trips, slices, isolation, type mismatch, cleanup.

mod common;

use common::TestPrefix;
use hubwatch::contract::{AccelSample, ImpedancePoint, Qos, SweepHeader, TipEstimate};
use hubwatch::transport::{
    Publisher, SlicePublisher, SliceSubscriber, Subscriber, TransportError, create_node,
};

#[test]
fn fixed_messages_round_trip_in_order() {
    let p = TestPrefix::new();
    {
        let node = create_node(&p.prefix, "rt").unwrap();
        let qos = Qos::accel(1000.0, 1.0);
        let publisher = Publisher::<AccelSample>::open(&node, "hubwatch/accel/0", &qos).unwrap();
        let sub = Subscriber::<AccelSample>::open(&node, "hubwatch/accel/0", &qos, true).unwrap();
        for seq in 0..500u64 {
            let s = AccelSample {
                seq,
                t_acq_ns: seq * 10,
                accel_mps2: seq as f64 * 0.5,
                sensor_id: 0,
                flags: 0,
            };
            assert_eq!(publisher.send(s).unwrap(), 1);
        }
        let mut got = Vec::new();
        while let Some(s) = sub.receive().unwrap() {
            got.push(s);
        }
        assert_eq!(got.len(), 500);
        assert!(
            got.iter()
                .enumerate()
                .all(|(i, s)| s.seq == i as u64 && s.accel_mps2 == i as f64 * 0.5)
        );
    }
    assert_eq!(
        hubwatch::transport::cleanup::clean_prefix(&p.prefix)
            .unwrap()
            .alive_nodes,
        0
    );
    assert!(p.leftovers().is_empty(), "left over: {:?}", p.leftovers());
}

#[test]
fn a_1601_point_sweep_arrives_intact_with_its_header() {
    let p = TestPrefix::new();
    let node = create_node(&p.prefix, "sw").unwrap();
    let qos = Qos::impedance();
    let publisher = SlicePublisher::<ImpedancePoint, SweepHeader>::open(
        &node,
        "hubwatch/impedance/4",
        &qos,
        1601,
    )
    .unwrap();
    let sub = SliceSubscriber::<ImpedancePoint, SweepHeader>::open(
        &node,
        "hubwatch/impedance/4",
        &qos,
        false,
    )
    .unwrap();
    let n = 1601;
    let header = SweepHeader {
        seq: 7,
        bolt_id: 4,
        n_points: n as u32,
        f_start_hz: 40e3,
        f_stop_hz: 60e3,
        ..Default::default()
    };
    let point = |i: usize| ImpedancePoint {
        freq_hz: 40e3 + 12.5 * i as f64,
        z_re_ohm: i as f64,
        z_im_ohm: -(i as f64),
    };
    publisher.send_with(header, n, point).unwrap();
    let ok = sub
        .receive_with(|h, pts| {
            *h == header && pts.len() == n && pts.iter().enumerate().all(|(i, q)| *q == point(i))
        })
        .unwrap();
    assert_eq!(ok, Some(true));
    // Longer than the publisher was sized for: a clear error, nothing sent.
    assert!(matches!(
        publisher.send_with(header, n + 1, point),
        Err(TransportError::Loan(_))
    ));
    assert_eq!(sub.receive_with(|_, _| ()).unwrap(), None);
}

#[test]
fn two_prefixes_with_the_same_service_names_do_not_see_each_other() {
    let a = TestPrefix::new();
    let b = TestPrefix::new();
    let na = create_node(&a.prefix, "a").unwrap();
    let nb = create_node(&b.prefix, "b").unwrap();
    let qos = Qos::latest();
    let pa = Publisher::<TipEstimate>::open(&na, "hubwatch/tip", &qos).unwrap();
    let sa = Subscriber::<TipEstimate>::open(&na, "hubwatch/tip", &qos, false).unwrap();
    let sb = Subscriber::<TipEstimate>::open(&nb, "hubwatch/tip", &qos, false).unwrap();
    assert_eq!(
        pa.send(TipEstimate {
            seq: 1,
            ..Default::default()
        })
        .unwrap(),
        1
    );
    assert_eq!(sa.receive().unwrap().map(|e| e.seq), Some(1));
    assert_eq!(sb.receive().unwrap(), None);
}

#[test]
fn a_type_mismatch_names_both_types_and_sizes() {
    let p = TestPrefix::new();
    let node = create_node(&p.prefix, "mm").unwrap();
    let _pub = Publisher::<AccelSample>::open(&node, "hubwatch/tip", &Qos::latest()).unwrap();
    let err = match Subscriber::<TipEstimate>::open(&node, "hubwatch/tip", &Qos::latest(), false) {
        Ok(_) => panic!("opened a service of another type"),
        Err(e) => e,
    };
    let msg = err.to_string();
    assert!(
        matches!(err, TransportError::IncompatibleType { .. }),
        "{msg}"
    );
    assert_eq!(
        msg,
        "service hubwatch/tip: type mismatch: this process uses hubwatch.TipEstimate.v1 (72 bytes), \
         the running service carries hubwatch.AccelSample.v1 (32 bytes)"
    );
}

#[test]
fn a_bad_prefix_is_refused_with_its_text() {
    let e = create_node("no/slash", "x")
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(e.contains("no/slash"), "{e}");
}
