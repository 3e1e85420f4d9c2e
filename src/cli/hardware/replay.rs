//! `hubwatch replay`: a recording (MCAP) or CSV files published on the same services as the
//! live sensors, so replay can stand in for `sensor-sim` in `hubwatch up`. Everything is read
//! and checked before the first message goes out ([`crate::tools::replay`]).

use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::bail;
use clap::Args;

use crate::cli::common::SetArgs;
use crate::formats::mcap::{Recorded, read_recording};
use crate::latency::now_ns;
use crate::tools::replay::{self, Schedule, Speed};
use crate::tools::replayer::Replayer;
use crate::transport::{create_node, signal};

/// `hubwatch replay`
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// MCAP recording from `hubwatch record`.
    #[arg(required_unless_present_any = ["tip_csv", "sweep_csv"])]
    pub recording: Option<PathBuf>,
    /// A tip CSV (docs/csv.md): its accel_mps2 column goes out on hubwatch/accel/<sensor>,
    /// spaced by t_s (or 1/stream.accel_rate_hz without it).
    #[arg(long, conflicts_with = "recording")]
    pub tip_csv: Option<PathBuf>,
    /// Sweep CSVs (docs/csv.md, `# bolt_id = N` required), one sweep each (repeatable).
    #[arg(long, conflicts_with = "recording")]
    pub sweep_csv: Vec<PathBuf>,
    /// Spacing of CSV sweeps of one bolt, s.
    #[arg(long, value_name = "DURATION", value_parser = crate::cli::common::parse_duration_s, default_value_t = 1.0)]
    pub sweep_period_s: f64,
    /// 1 = original pacing, N = N times faster, max = as fast as possible (a consumer whose
    /// buffer of stream.buffer_s seconds overflows then loses data, visible in its seq gaps).
    #[arg(long, default_value = "1")]
    pub speed: Speed,
    /// Wait this long for a subscriber on every service before the first message (0: do not).
    #[arg(long, value_name = "DURATION", value_parser = crate::cli::common::parse_duration0_s, default_value_t = 10.0)]
    pub wait_subscribers_s: f64,
    /// Keep the publishers this long after the last message (a sample lives in its
    /// publisher's memory, so a slow reader needs it alive), s.
    #[arg(long, value_name = "DURATION", value_parser = crate::cli::common::parse_duration0_s, default_value_t = 1.0)]
    pub linger_s: f64,
    /// Leave out bad messages (time going back, non-finite or implausible values, wrong ids,
    /// seq going back), counted, instead of refusing the whole input.
    #[arg(long)]
    pub skip_bad: bool,
    /// Largest plausible |acceleration|, m/s²: samples beyond it are bad.
    #[arg(long, default_value_t = 2000.0)]
    pub max_accel_mps2: f64,
    /// Longest wait between two messages, s: longer gaps in the input are shortened to it
    /// (and counted), so a stamp far in the future never hangs replay.
    #[arg(long, value_name = "DURATION", value_parser = crate::cli::common::parse_duration_s, default_value_t = 5.0)]
    pub max_gap_s: f64,
    /// Accept a recording that ends inside a record (a killed recorder's `.partial` file, a
    /// full disk): replay the messages of its complete chunks. CRC and length errors are
    /// refused all the same.
    #[arg(long)]
    pub partial: bool,
    /// Which set.
    #[command(flatten)]
    pub set: SetArgs,
}

impl ReplayArgs {
    /// The messages to publish, read and checked in full, the recording's count of output
    /// messages (not replayed) and the count of bad messages left out.
    ///
    /// # Errors
    /// Bad files, naming file and position.
    pub fn load(&self, sensor_id: u32, rate_hz: f64) -> anyhow::Result<(Vec<Recorded>, u64, u64)> {
        let checks = replay::Checks {
            max_accel_mps2: self.max_accel_mps2,
            skip_bad: self.skip_bad,
        };
        self.check_kinds()?;
        if let Some(r) = &self.recording {
            let rec = read_recording(r, self.partial)?;
            if let Some(t) = &rec.truncated {
                eprintln!(
                    "replay: {} ends at byte {} inside a record ({}); replaying the {} input \
                     message(s) of its complete chunks",
                    r.display(),
                    t.at_byte,
                    t.reason,
                    rec.inputs.len()
                );
            }
            let c = replay::check_inputs(&r.display().to_string(), rec.inputs, checks)?;
            return Ok((c.items, rec.outputs, c.skipped));
        }
        let items = replay::csv_items(
            self.tip_csv.as_deref(),
            &self.sweep_csv,
            sensor_id,
            rate_hz,
            self.sweep_period_s,
            checks,
        )?;
        Ok((items.items, 0, items.skipped))
    }

    /// An obvious mix-up (a CSV as the recording, a recording as a CSV, one CSV kind for
    /// the other) is refused naming the flag that takes it.
    fn check_kinds(&self) -> anyhow::Result<()> {
        use crate::formats::sniff::{FileKind, expect_for_replay};
        let given = self.recording.iter().map(|p| (p, FileKind::Mcap));
        let tips = self.tip_csv.iter().map(|p| (p, FileKind::TipCsv));
        let sweeps = self.sweep_csv.iter().map(|p| (p, FileKind::SweepCsv));
        for (path, want) in given.chain(tips).chain(sweeps) {
            expect_for_replay(path, want).map_err(|e| anyhow::anyhow!("replay: {e}"))?;
        }
        Ok(())
    }

    /// Publishes everything, paced, then checks that every message read was published.
    ///
    /// # Errors
    /// Bad input, transport failures, no subscriber in time, or a count mismatch.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let cfg = self.set.load()?;
        let (items, outputs, skipped) =
            self.load(cfg.stream.sensor_id, cfg.stream.accel_rate_hz)?;
        let Some(first) = items.first() else {
            bail!("nothing to replay: no accel or sweep messages in the input");
        };
        let node = create_node(
            &cfg.global.prefix,
            &format!("replay-{}", std::process::id()),
        )?;
        let replayer = Replayer::open(&node, &cfg, &items)?;
        replayer.wait_subscribers(&node, self.wait_subscribers_s)?;
        eprintln!(
            "replay: {} message(s) on {} service(s) at speed {}",
            items.len(),
            replayer.services(),
            self.speed
        );
        let schedule = Schedule::new(now_ns(), first.t_orig_ns, self.speed, self.max_gap_s);
        let done = replayer.run(&node, &items, schedule)?;
        signal::sleep(
            &node,
            Duration::from_secs_f64(self.linger_s.clamp(0.0, 60.0)),
        );
        writeln!(
            out,
            "replayed {} of {} message(s) ({} accel, {} sweeps) in {:.3} s; {outputs} output \
             message(s) in the recording not replayed",
            done.published,
            items.len(),
            done.accel,
            done.sweeps,
            done.took_s
        )?;
        if skipped > 0 || done.gaps_shortened > 0 {
            writeln!(
                out,
                "left out {skipped} bad message(s) (--skip-bad); shortened {} gap(s) to \
                 --max-gap-s {} s",
                done.gaps_shortened, self.max_gap_s
            )?;
        }
        if done.published != items.len() as u64 {
            bail!(
                "count check failed: read {}, published {}",
                items.len(),
                done.published
            );
        }
        Ok(())
    }
}
