//! `motiond replay`: the daemon's engine run offline over a recorded flight (see
//! `motiond_tools::replay`).

use std::path::PathBuf;
use std::process::ExitCode;

use motiond_tools::replay::{self, Options};

/// Arguments of `motiond replay`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Flight CSV (columns of data/jsbsim-737-doublets.csv).
    #[arg(long)]
    pub input: PathBuf,
    /// Output CSV, one row per pipeline step.
    #[arg(long)]
    pub output: PathBuf,
    /// Pipeline rate, Hz.
    #[arg(long, default_value_t = 500.0)]
    pub rate: f64,
    /// TOML file of washout parameters (partial; the rest from the preset it names, else the
    /// default preset).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Print the fidelity summary (input at the centroid vs felt cue, excursions).
    #[arg(long)]
    pub summary: bool,
    /// With --summary: print it as JSON keyed by channel.
    #[arg(long, requires = "summary")]
    pub json: bool,
    /// Also write the diagnostic columns: the limits braking used (`xb_neg … zb_pos`), the
    /// commanded rates and accelerations (`xdot … phidot`, `xddot … zddot`) and the
    /// feasibility stage's flags (`scaled`: it scaled the step; `fallback`: legs set one
    /// by one).
    #[arg(long)]
    pub diagnostics: bool,
    /// Start from neutral instead of using the seed's trim option (hold-mode iteration of
    /// θ, φ on the first sample until the error signals vanish, before the first row).
    #[arg(long)]
    pub no_trim: bool,
}

/// Run the subcommand.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    replay::run(&Options {
        input: args.input,
        output: args.output,
        rate_hz: args.rate,
        params: args.params,
        summary: args.summary,
        json: args.json,
        diagnostics: args.diagnostics,
        no_trim: args.no_trim,
    })
}
