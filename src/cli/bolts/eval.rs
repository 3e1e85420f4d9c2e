//! `hubwatch eval bolts`: runs [`crate::sim::bolts::eval`], prints its Markdown report and,
//! with `--plot DIR`, draws the paper's Figures 5 and 7 ([`crate::plot::bolts`]).

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

use crate::bolts::ClassifierConfig;
use crate::plot::bolts as plots;
use crate::sim::bolts::eval::{self, EvalOptions, markdown};

/// `hubwatch eval bolts`
#[derive(Debug, Args)]
pub struct EvalBoltsArgs {
    /// Write the figures (PNG) into this directory.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Smaller campaign (about 10x faster; numbers are noisier).
    #[arg(long)]
    pub quick: bool,
    /// Seed of the calibration campaign (the shipped calibration uses 1).
    #[arg(long, default_value_t = 1)]
    pub seed_cal: u64,
    /// Seed of the test washers and noise.
    #[arg(long, default_value_t = 2)]
    pub seed_test: u64,
    /// Washer-to-washer damping scatter, 1σ fraction (calibration and test populations).
    #[arg(long, default_value_t = 0.04)]
    pub scatter: f64,
    /// Measurement noise, std of Re and Im relative to |Z|.
    #[arg(long, default_value_t = 0.002)]
    pub noise_rel: f64,
}

impl EvalBoltsArgs {
    /// Runs the command.
    ///
    /// # Errors
    /// Bad options, simulator or classifier set-up errors, or when a figure cannot be written.
    pub fn run(&self, out: &mut dyn Write) -> anyhow::Result<()> {
        let bar = crate::cli::progress::Bar::new(eval::STAGES as u64, "eval bolts", !self.quick);
        let options = EvalOptions {
            quick: self.quick,
            seed_cal: self.seed_cal,
            seed_test: self.seed_test,
            scatter: self.scatter,
            noise_rel: self.noise_rel,
        };
        let r = eval::run_with(options, &mut |done, _, what| bar.set(done as u64, what))?;
        bar.finish();
        let mut text = String::new();
        markdown::write_report(&mut text, &r)?;
        out.write_all(text.as_bytes())?;
        if let Some(dir) = &self.plot {
            let c = &r.calibration;
            let th = ClassifierConfig::default().thresholds;
            let p7 = plots::figure7(dir, &c.samples, &r.hub_points, &c.calibration, &th)?;
            let p5 = plots::figure5(dir, &r.cx100.scenario.bolt_ids, &r.cx100.damage)?;
            writeln!(out, "\nwrote {} and {}", p7.display(), p5.display())?;
        }
        Ok(())
    }
}
