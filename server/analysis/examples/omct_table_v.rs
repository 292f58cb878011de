//! The OMCT of the daemon's engine (washout, supervisor, output limiter) of a configuration, or of one
//! of its presets, printed as a table; the Bode plots and JSON go to `--out`.
//!
//! `cargo run --release -p motiond-analysis --example omct_table_v -- [--preset table-v]
//! [--config FILE] [--out DIR] [--json] [--servo] [--jobs N]`

use clap::Parser;
use motiond_analysis::run::write_outputs;
use motiond_analysis::system::EngineSystem;
use motiond_analysis::{run, Args};
use motiond_core::washout::Preset;

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    args: Args,
    /// Replace the configuration's washout parameters by this preset (table-v, motiond-1, motiond-2).
    #[arg(long)]
    preset: Option<String>,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let cli = Cli::parse();
    let preset = match &cli.preset {
        Some(name) => Some(Preset::from_name(name).ok_or(format!("unknown preset {name}"))?),
        None => None,
    };
    let mut args = cli.args.clone();
    let out = args.out.take();
    let t0 = std::time::Instant::now();
    let mut report = run(&args, |config: &motiond_config::Config| {
        let mut c = config.clone();
        if let Some(p) = preset {
            c.washout = p.params();
        }
        EngineSystem::from_config(&c)
    })?;
    let elapsed = t0.elapsed();
    if let Some(p) = preset {
        report.system = format!("preset {}", p.name());
    }
    if let Some(dir) = out {
        write_outputs(&report, &dir)?;
    }
    if cli.args.json {
        println!("{}", report.to_json()?);
    } else {
        print!("{}", report.to_text());
    }
    eprintln!(
        "{} points in {:.2} s",
        report.points.len(),
        elapsed.as_secs_f64()
    );
    Ok(())
}
