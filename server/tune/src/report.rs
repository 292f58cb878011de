//! What `motiond tune` prints and writes: the search space (`--list`), the fidelity table
//! before and after, the TOML result (a `[washout]` table: `motiond run --config` and
//! `motiond replay --params` read it) commented with the objective, the flights and the
//! table, and the same as one JSON document (`--json`).

use std::fmt::Write as _;
use std::io::Write;

use motiond_tools::flight::fidelity::{display_scale, Summary, CHANNELS};
use motiond_tools::flight::params::to_table;

use crate::objective::FORMULA;
use crate::{Args, Problem, Tuned};

/// `--list`: the search space.
pub fn print_space(out: &mut impl Write, p: &Problem) -> std::io::Result<()> {
    writeln!(
        out,
        "search space ({} parameters; start: {}; every candidate is also checked by \
         WashoutParams::validate_for_rate at {} Hz):",
        p.space.len(),
        p.start_name,
        p.base.rate_hz()
    )?;
    writeln!(
        out,
        "{:<38}{:>10}{:>10}  {:<6}{:>12}  what",
        "name", "min", "max", "scale", "start"
    )?;
    for q in &p.space {
        writeln!(
            out,
            "{:<38}{:>10}{:>10}  {:<6}{:>12.6}  {}",
            q.name,
            q.lo,
            q.hi,
            match q.scale {
                crate::space::Scale::Linear => "lin",
                crate::space::Scale::Log => "log",
            },
            q.get(&p.start),
            q.what
        )?;
    }
    let named = crate::space::opt_in();
    let left: Vec<&str> = named
        .iter()
        .filter(|q| !p.space.iter().any(|s| s.name == q.name))
        .map(|q| q.name)
        .collect();
    if !left.is_empty() {
        writeln!(
            out,
            "opt-in, tuned only when named (`--param default,NAME`): {}",
            left.join(", ")
        )?;
    }
    Ok(())
}

fn cell(s: &Summary, k: usize) -> String {
    let Some(c) = s.channels.get(CHANNELS[k]) else {
        return "-".into();
    };
    if c.content {
        format!(
            "{:+.2}/{:.2}",
            c.correlation.unwrap_or(f64::NAN),
            c.gain.unwrap_or(f64::NAN)
        )
    } else {
        let std = c.false_cue.map_or(c.felt_std, |f| f.felt_std) * display_scale(k);
        format!("fc {std:.3}")
    }
}

/// The fidelity table, one line per flight and state (before/after): correlation/gain per
/// channel with content, the false-cue std (m/s², °/s) without; the steps past a limit.
pub fn fidelity_table(t: &Tuned, prefix: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{prefix}{:<34}{:<10}{:<8}{:>13}{:>13}{:>13}{:>13}{:>13}{:>13}{:>8}{:>8}",
        "flight", "role", "params", "fx", "fy", "fz", "p", "q", "r", "tilt99", "limits"
    );
    for f in &t.flights {
        for (state, sum) in [("before", &f.before), ("after", &f.after)] {
            let _ = write!(s, "{prefix}{:<34}{:<10}{:<8}", f.flight, f.role, state);
            for k in 0..6 {
                let _ = write!(s, "{:>13}", cell(sum, k));
            }
            let _ = writeln!(
                s,
                "{:>8.2}{:>8}",
                sum.tilt_rate.p99_radps.to_degrees(),
                sum.violations.hard()
            );
        }
    }
    let _ = writeln!(
        s,
        "{prefix}(cells: correlation/LS gain where the aircraft has content; `fc σ`: the false \
         cue's std, m/s² or °/s, where it has none; tilt99: tilt rate p99, °/s; limits: steps \
         past a limit)"
    );
    s
}

/// The OMCT term's points before and after (with `--weight omct=e_o > 0`): gain and phase
/// per point, and the penalty `P`; empty without the term.
pub fn omct_table(t: &Tuned, prefix: &str) -> String {
    let mut s = String::new();
    let Some((before, after)) = &t.omct else {
        return s;
    };
    let _ = writeln!(
        s,
        "{prefix}OMCT term (gain/phase °, felt on aircraft rate): P {:.4} before, {:.4} after",
        before.penalty, after.penalty
    );
    let _ = writeln!(
        s,
        "{prefix}{:<8}{:>10}{:>16}{:>16}",
        "test", "ω rad/s", "before", "after"
    );
    for (b, a) in before.points.iter().zip(&after.points) {
        let _ = writeln!(
            s,
            "{prefix}{:<8}{:>10.3}{:>16}{:>16}",
            b.test.name(),
            b.frequency_radps,
            format!("{:.3}/{:+.1}", b.gain, b.phase_deg),
            format!("{:.3}/{:+.1}", a.gain, a.phase_deg)
        );
    }
    s
}

/// The summary printed after a run (without --json).
pub fn print_table(out: &mut impl Write, p: &Problem, t: &Tuned) -> std::io::Result<()> {
    writeln!(
        out,
        "tune: {} evaluations ({} rejected), {} generations, {:.1} s on {} jobs ({:.1} evals/s){}",
        t.evaluations,
        t.rejected,
        t.generations,
        t.wall_s,
        t.jobs,
        t.evaluations as f64 / t.wall_s.max(1e-9),
        if t.interrupted { "; interrupted" } else { "" }
    )?;
    writeln!(
        out,
        "objective J: {:.4} at the start ({}), {:.4} tuned",
        t.objective_before, p.start_name, t.objective_after
    )?;
    write!(out, "{}", fidelity_table(t, ""))?;
    write!(out, "{}", omct_table(t, ""))
}

/// The command line that reproduces the run.
pub fn command_line(args: &Args) -> String {
    let mut c = String::from("motiond tune");
    for f in &args.flights {
        let _ = write!(c, " --flight {}", f.display());
    }
    for f in &args.holdouts {
        let _ = write!(c, " --holdout {}", f.display());
    }
    if let Some(f) = &args.from {
        let _ = write!(c, " --from {f}");
    }
    if let Some(f) = &args.config {
        let _ = write!(c, " --config {}", f.display());
    }
    let _ = write!(
        c,
        " --evaluations {} --seed {}",
        args.evaluations, args.seed
    );
    if let Some(j) = args.jobs {
        let _ = write!(c, " --jobs {j}");
    }
    for w in &args.weights {
        let _ = write!(c, " --weight {w}");
    }
    for p in &args.params {
        let _ = write!(c, " --param {p}");
    }
    if (args.sigma - 0.15).abs() > 0.0 {
        let _ = write!(c, " --sigma {}", args.sigma);
    }
    if let Some(p) = args.population {
        let _ = write!(c, " --population {p}");
    }
    if let Some(o) = &args.out {
        let _ = write!(c, " --out {}", o.display());
    }
    c
}

/// The TOML file: comments, then `[washout]` with `preset` and every key. A function of the
/// inputs, the seed and the job count only (no wall time: the same command writes the same
/// bytes; the time is on stdout and in `--json`).
pub fn toml_document(p: &Problem, t: &Tuned, args: &Args) -> Result<String, toml::ser::Error> {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Washout parameters fitted by motiond tune to recorded flights."
    );
    let _ = writeln!(s, "# command: {}", command_line(args));
    let _ = writeln!(
        s,
        "# started from: {}; every key below is set (not a difference to the preset)",
        p.start_name
    );
    let _ = writeln!(s, "# objective: {FORMULA}");
    let w = &p.weights;
    let _ = writeln!(
        s,
        "# weights: channels fx fy fz p q r = {:?}; a (nrms) {}, b (gain) {}, g0 {}, h (goal) {}, \
         d (false cue) {}, e (range) {}{}{}",
        w.channel,
        w.nrms,
        w.gain,
        w.gain_target,
        w.goal,
        w.false_cue,
        w.range,
        if w.sustained > 0.0 {
            format!(", e_s (sustained) {}", w.sustained)
        } else {
            String::new()
        },
        if w.omct > 0.0 {
            format!(", e_o (omct) {}", w.omct)
        } else {
            String::new()
        }
    );
    let _ = writeln!(
        s,
        "# J: {:.4} at the start, {:.4} tuned; {} evaluations ({} rejected), {} generations, \
         seed {}, {} jobs{}",
        t.objective_before,
        t.objective_after,
        t.evaluations,
        t.rejected,
        t.generations,
        t.seed,
        t.jobs,
        if t.interrupted {
            " (interrupted: the best so far)"
        } else {
            ""
        }
    );
    let names = |flights: &[crate::evaluate::Flight]| {
        flights
            .iter()
            .map(|f| f.path.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let _ = writeln!(s, "# training flights: {}", names(&p.training));
    let _ = writeln!(s, "# hold-out flights: {}", names(&p.holdout));
    let limiter = p.base.limiter();
    let _ = writeln!(
        s,
        "# base: {} Hz, output limiter {:.3} … {:.3} m, {} m/s, {:.3} m/s²",
        p.base.rate_hz(),
        limiter.lo_m,
        limiter.hi_m,
        limiter.velocity_limit_mps,
        limiter.accel_limit_mps2
    );
    let _ = writeln!(s, "#");
    let _ = writeln!(s, "# fidelity before → after:");
    s.push_str(&fidelity_table(t, "# "));
    s.push_str(&omct_table(t, "# "));
    let _ = writeln!(s);
    let mut table = to_table(&t.params)?;
    let preset = table.remove("preset");
    let _ = writeln!(s, "[washout]");
    if let Some(v) = preset {
        let _ = writeln!(s, "preset = {v}");
    }
    // The nested tables as [washout.…] sections.
    let mut washout = toml::Table::new();
    washout.insert("washout".into(), toml::Value::Table(table));
    let body = toml::to_string(&washout)?;
    s.push_str(body.trim_start_matches("[washout]\n"));
    Ok(s)
}

/// The same as one JSON document.
pub fn json_document(p: &Problem, t: &Tuned, args: &Args) -> serde_json::Value {
    serde_json::json!({
        "command": command_line(args),
        "from": p.start_name,
        "objective": {
            "formula": FORMULA,
            "weights": p.weights,
            "before": t.objective_before,
            "after": t.objective_after,
        },
        "evaluations": t.evaluations,
        "rejected": t.rejected,
        "generations": t.generations,
        "seed": t.seed,
        "jobs": t.jobs,
        "wall_s": t.wall_s,
        "evals_per_s": t.evaluations as f64 / t.wall_s.max(1e-9),
        "interrupted": t.interrupted,
        "training": p.training.iter().map(|f| f.path.display().to_string()).collect::<Vec<_>>(),
        "holdout": p.holdout.iter().map(|f| f.path.display().to_string()).collect::<Vec<_>>(),
        "washout": serde_json::to_value(t.params).unwrap_or(serde_json::Value::Null),
        "flights": t.flights,
        "omct": t.omct.as_ref().map(|(before, after)| serde_json::json!({
            "before": before,
            "after": after,
        })),
    })
}
