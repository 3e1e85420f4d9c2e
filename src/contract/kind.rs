//! Which message type a service name carries, and the stamps every message has, so tools
//! (`echo`, `hz`, `check-source`) can work on any service by name.

use super::messages::*;
use super::service::{self, Qos};

/// The kinds of service in the contract.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ServiceKind {
    /// `hubwatch/accel/<sensor>`
    Accel,
    /// `hubwatch/impedance/<bolt>`
    Impedance,
    /// `hubwatch/tip`
    Tip,
    /// `hubwatch/bolts`
    Bolts,
    /// `hubwatch/truth/tip`
    TruthTip,
    /// `hubwatch/truth/bolts`
    TruthBolts,
    /// `hubwatch/stats`
    Stats,
}

impl ServiceKind {
    /// The kind of a service name (`hubwatch/tip` or `/hubwatch/tip`), or `None` for a name
    /// outside the contract.
    pub fn from_name(name: &str) -> Option<ServiceKind> {
        let name = service::normalize(name);
        let id_ok = |rest: &str| !rest.is_empty() && rest.parse::<u32>().is_ok();
        if let Some(rest) = name.strip_prefix(service::ACCEL_PREFIX) {
            return id_ok(rest).then_some(ServiceKind::Accel);
        }
        if let Some(rest) = name.strip_prefix(service::IMPEDANCE_PREFIX) {
            return id_ok(rest).then_some(ServiceKind::Impedance);
        }
        match name {
            service::TIP => Some(ServiceKind::Tip),
            service::BOLTS => Some(ServiceKind::Bolts),
            service::TRUTH_TIP => Some(ServiceKind::TruthTip),
            service::TRUTH_BOLTS => Some(ServiceKind::TruthBolts),
            service::STATS => Some(ServiceKind::Stats),
            _ => None,
        }
    }

    /// The QoS a service of this kind is created with, in a set whose accelerometer streams at
    /// `rate_hz` with `buffer_s` seconds of subscriber buffer: the builder the creator and every
    /// opener (services, `record`, `replay`, `check-source`) use, so they cannot disagree.
    pub fn qos(self, rate_hz: f64, buffer_s: f64) -> Qos {
        match self {
            ServiceKind::Accel => Qos::accel(rate_hz, buffer_s),
            ServiceKind::Tip | ServiceKind::TruthTip => Qos::tip(rate_hz, buffer_s),
            ServiceKind::Impedance => Qos::impedance(),
            ServiceKind::Bolts | ServiceKind::TruthBolts => Qos::latest(),
            ServiceKind::Stats => Qos::stats(),
        }
    }
}

/// A message with a sequence number and stamps.
pub trait Stamped {
    /// The sequence number (per publisher, +1 per message: the contract's `seq` rule).
    fn seq(&self) -> u64;
    /// The acquisition (or sending, for stats) time, CLOCK_MONOTONIC ns.
    fn t_acq_ns(&self) -> u64;
    /// The publisher's own stamp, never decreasing from one publisher: what the `seq` rule
    /// checks. `t_acq_ns` for sources and truth, `t_est_ns` for answers (`tip`, `bolts`: the
    /// classifier answers sweeps of several bolts, so their acquisition stamps interleave),
    /// `t_ns` for heartbeats.
    fn stamp_ns(&self) -> u64 {
        self.t_acq_ns()
    }
    /// Which sensor, bolt or process a message is about, for display. Not for `seq`
    /// tracking: the rule keys by publisher origin (`docs/contract.md`).
    fn source_key(&self) -> u64 {
        0
    }
}

macro_rules! stamped {
    ($($t:ty => $s:ident, $time:ident, $stamp:ident, |$m:ident| $key:expr);* $(;)?) => {
        $(impl Stamped for $t {
            fn seq(&self) -> u64 { self.$s }
            fn t_acq_ns(&self) -> u64 { self.$time }
            fn stamp_ns(&self) -> u64 { self.$stamp }
            fn source_key(&self) -> u64 { let $m = self; $key }
        })*
    };
}

stamped! {
    AccelSample => seq, t_acq_ns, t_acq_ns, |m| u64::from(m.sensor_id);
    SweepHeader => seq, t_acq_ns, t_acq_ns, |m| u64::from(m.bolt_id);
    TipEstimate => seq, t_acq_ns, t_est_ns, |_m| 0;
    BoltStatus => seq, t_acq_ns, t_est_ns, |m| u64::from(m.bolt_id);
    TipTruth => seq, t_acq_ns, t_acq_ns, |_m| 0;
    BoltTruth => seq, t_acq_ns, t_acq_ns, |m| u64::from(m.bolt_id);
    ProcessStats => seq, t_ns, t_ns, |m| u64::from(m.pid);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_map_to_kinds() {
        assert_eq!(
            ServiceKind::from_name("hubwatch/accel/0"),
            Some(ServiceKind::Accel)
        );
        assert_eq!(
            ServiceKind::from_name("hubwatch/impedance/29"),
            Some(ServiceKind::Impedance)
        );
        assert_eq!(
            ServiceKind::from_name("hubwatch/stats"),
            Some(ServiceKind::Stats)
        );
        assert_eq!(
            ServiceKind::from_name("/hubwatch/impedance/29"),
            Some(ServiceKind::Impedance)
        );
        assert_eq!(
            ServiceKind::from_name("/hubwatch/tip"),
            Some(ServiceKind::Tip)
        );
        assert_eq!(ServiceKind::from_name("//hubwatch/tip"), None);
        assert_eq!(ServiceKind::from_name("hubwatch/accel/"), None);
        assert_eq!(ServiceKind::from_name("hubwatch/accel/x"), None);
        assert_eq!(ServiceKind::from_name("hubwatch/nothing"), None);
    }
}
