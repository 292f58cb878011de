//! `motiond omct [--config FILE] [--preset NAME] [--out DIR] [--json] [--servo] [--jobs N]`:
//! the Objective Motion Cueing Test of a configuration's washout (the `motiond-analysis`
//! crate does the work; this is its thin command).

use std::process::ExitCode;

use anyhow::Context;
use motiond_analysis::run::write_outputs;
use motiond_analysis::system::EngineSystem;
use motiond_core::cueing::Algorithm;
use motiond_core::washout::Preset;

/// Arguments of `motiond omct`.
///
/// Its own group id: clap names the group of an `Args` struct after the type, and the
/// flattened `motiond_analysis::Args` is an `Args` too (a duplicate group id is a panic of
/// clap's debug assertions).
#[derive(Debug, clap::Args)]
#[group(id = "omct_command")]
pub struct Args {
    #[command(flatten)]
    omct: motiond_analysis::Args,
    /// Replace the configuration's washout parameters by this preset (table-v, motiond-1, motiond-2).
    #[arg(long)]
    preset: Option<String>,
}

/// Run the subcommand.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let preset = match &args.preset {
        Some(name) => Some(Preset::from_name(name).with_context(|| {
            format!(
                "--preset: unknown preset `{name}` (expected one of {})",
                Preset::ALL.map(|p| p.name()).join(", ")
            )
        })?),
        None => None,
    };
    let mut omct = args.omct.clone();
    let out = omct.out.take();
    let mut report = motiond_analysis::run(&omct, |config: &motiond_config::Config| {
        let mut c = config.clone();
        if let Some(p) = preset {
            // A preset is the Langley washout's parameters.
            if c.cueing.algorithm != Algorithm::Langley {
                return Err(motiond_analysis::OmctError::System(Box::from(format!(
                    "--preset {}: cueing.algorithm is \"{}\", and presets are the \
                     \"langley\" algorithm's parameters",
                    p.name(),
                    c.cueing.algorithm
                ))));
            }
            c.washout = p.params();
        }
        EngineSystem::from_config(&c)
    })?;
    if let Some(p) = preset {
        report.system = format!("preset {}", p.name());
    }
    if let Some(dir) = out {
        write_outputs(&report, &dir)?;
    }
    if omct.json {
        println!("{}", report.to_json()?);
    } else {
        print!("{}", report.to_text());
    }
    Ok(ExitCode::SUCCESS)
}
