//! Whether what a view shows is current. Each bolt's light and the tip estimate have a
//! staleness window from the configuration; before the first reading a view shows "no data",
//! and past the window "stale", never the last value as if it were current. A reading's time is
//! its acquisition stamp, capped at when it arrived (an old message from a service's history is
//! old; a stamp from the future does not keep a light fresh).

use crate::config::Config;
use crate::contract::bolt_status;

/// The staleness windows of the views.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Freshness {
    /// A bolt's reading is stale after this long, ns (`StreamConfig::bolt_stale_after_s`:
    /// 4 × `[stream] sweep_period_s`, at least `[stream] stale_after_s`).
    pub bolt_stale_ns: u64,
    /// The tip estimate is stale after this long, ns (`[stream] stale_after_s`).
    pub tip_stale_ns: u64,
}

impl Freshness {
    /// The windows of `cfg`.
    #[must_use]
    pub fn from_config(cfg: &Config) -> Self {
        Freshness {
            bolt_stale_ns: secs_to_ns(cfg.stream.bolt_stale_after_s()),
            tip_stale_ns: secs_to_ns(cfg.stream.stale_after_s),
        }
    }
}

fn secs_to_ns(s: f64) -> u64 {
    // Validated ranges keep this finite and small; `as` saturates anyway.
    (s * 1e9) as u64
}

/// When a reading counts as taken: its stamp, but never later than its arrival.
#[must_use]
pub fn seen_at(t_acq_ns: u64, received_ns: u64) -> u64 {
    t_acq_ns.min(received_ns)
}

/// What a view shows for a bolt or the tip.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shown {
    /// No reading yet.
    NoData,
    /// The latest reading is older than its window.
    Stale,
    /// The latest reading is current; for a bolt, its wire status code.
    Current(u32),
}

impl Shown {
    /// Judges a latest reading seen at `seen_ns` (`None`: none yet) at `now_ns` against a
    /// window of `stale_ns`; `status` is the code to show when current.
    #[must_use]
    pub fn judge(seen_ns: Option<u64>, status: u32, now_ns: u64, stale_ns: u64) -> Self {
        match seen_ns {
            None => Shown::NoData,
            Some(t) if now_ns.saturating_sub(t) > stale_ns => Shown::Stale,
            Some(_) => Shown::Current(status),
        }
    }

    /// Lowercase name: `no data`, `stale`, or the status's name (`green`, …, `unknown`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Shown::NoData => "no data",
            Shown::Stale => "stale",
            Shown::Current(c) => bolt_status::name(c),
        }
    }

    /// The light of the live views, upper case and padded to one width.
    #[must_use]
    pub fn light(self) -> &'static str {
        match self {
            Shown::NoData => "NO DATA",
            Shown::Stale => "STALE  ",
            Shown::Current(bolt_status::GREEN) => "GREEN  ",
            Shown::Current(bolt_status::YELLOW) => "YELLOW ",
            Shown::Current(bolt_status::RED) => "RED    ",
            Shown::Current(bolt_status::INVALID) => "INVALID",
            Shown::Current(_) => "UNKNOWN",
        }
    }
}

/// An age for the views: `0.4 s`, or `-` when there is no reading.
#[must_use]
pub fn fmt_reading_age(seen_ns: Option<u64>, now_ns: u64) -> String {
    seen_ns.map_or("-".into(), |t| {
        format!("{:.1} s", now_ns.saturating_sub(t) as f64 * 1e-9)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_reading_or_an_old_one_is_never_shown_as_its_light() {
        let w = 2_000_000_000;
        assert_eq!(Shown::judge(None, bolt_status::GREEN, 10, w), Shown::NoData);
        // Exactly at the window still current; one ns past it stale.
        assert_eq!(
            Shown::judge(Some(1), bolt_status::GREEN, 1 + w, w),
            Shown::Current(bolt_status::GREEN)
        );
        assert_eq!(
            Shown::judge(Some(1), bolt_status::GREEN, 2 + w, w),
            Shown::Stale
        );
        // A reading stamped after `now` (clock of another host, or a forged stamp) is capped
        // at its arrival, so it ages from there.
        let seen = seen_at(u64::MAX, 5);
        assert_eq!(Shown::judge(Some(seen), 1, 5 + w + 1, w), Shown::Stale);
        assert_eq!(Shown::NoData.name(), "no data");
        assert_eq!(Shown::Current(0).name(), "unknown");
        assert_eq!(Shown::Current(0).light(), "UNKNOWN");
        for s in [
            Shown::NoData,
            Shown::Stale,
            Shown::Current(0),
            Shown::Current(9),
        ] {
            assert!(!s.light().contains("GREEN") && s.name() != "green");
        }
    }

    #[test]
    fn windows_come_from_the_stream_section() {
        let mut cfg = Config::embedded().expect("the embedded default parses");
        cfg.stream.sweep_period_s = 0.5;
        cfg.stream.stale_after_s = 0.5;
        let f = Freshness::from_config(&cfg);
        assert_eq!(f.bolt_stale_ns, 2_000_000_000);
        assert_eq!(f.tip_stale_ns, 500_000_000);
        cfg.stream.stale_after_s = 3.0;
        assert_eq!(Freshness::from_config(&cfg).bolt_stale_ns, 3_000_000_000);
        assert_eq!(fmt_reading_age(None, 9), "-");
        assert_eq!(fmt_reading_age(Some(1_000_000_000), 2_500_000_000), "1.5 s");
    }
}
