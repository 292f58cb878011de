//! The registration point of the cueing seam: [`Algorithm`], the shipped algorithms by the
//! name the configuration gives them (`[cueing] algorithm`), and [`Selected`], one
//! [`Cueing`] implementation over all of them with static `match` dispatch: no box, no
//! allocation per step, and with one variant each `match` compiles to the variant's own call.
//! The daemon, its fixed-rate thread, `motiond replay`, the demo, `motiond omct` and
//! `motiond tune` all build their algorithm here ([`Selected::new`]).
//!
//! # Registering an algorithm
//! With its module written (see [`super`]): one variant in each of the four enums of this
//! file ([`Algorithm`], [`Selected`], [`SelectedParams`], [`SelectedOutput`]), its arm in
//! each `match` (the compiler lists them), and its configuration section in [`Setup`] (and
//! `motiond-config`'s schema). Nothing else changes: the engine, the supervisor, the limiter,
//! the control path (`set-params` carries [`SelectedParams`]) and the tools are generic.

use std::fmt;

use serde::{Deserialize, Deserializer, Serialize};

use crate::aircraft::AircraftState;
use crate::centroid::CentroidOffsets;
use crate::geometry::Geometry;
use crate::limits::LegEnvelope;
use crate::monitor::FeltCue;
use crate::pipeline::{Flags, PipelineOutput};
use crate::pose::Pose;
use crate::washout::{ParamsError, WashoutParams};

use super::{CueFlags, CueOutput, Cueing, LangleyWashout};

/// A shipped cueing algorithm, by its configuration name (`[cueing] algorithm`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Algorithm {
    /// The Langley coordinated washout of the seed ([`LangleyWashout`]); its parameters are
    /// the configuration's `[washout]` section.
    #[default]
    #[serde(rename = "langley")]
    Langley,
}

impl Algorithm {
    /// Every shipped algorithm.
    pub const ALL: [Algorithm; 1] = [Algorithm::Langley];

    /// The configuration name.
    pub fn name(self) -> &'static str {
        match self {
            Algorithm::Langley => "langley",
        }
    }

    /// The algorithm of a configuration name.
    pub fn from_name(name: &str) -> Option<Algorithm> {
        Algorithm::ALL.into_iter().find(|a| a.name() == name)
    }

    /// The names, comma-separated (for error messages).
    pub fn names() -> String {
        Algorithm::ALL.map(Algorithm::name).join(", ")
    }
}

impl fmt::Display for Algorithm {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// What [`Selected::new`] builds an algorithm from: the base, the rate and each algorithm's
/// configuration section.
#[derive(Debug, Clone, Copy)]
pub struct Setup<'a> {
    /// The base the lengths are for.
    pub geometry: &'a Geometry,
    /// The fixed rate, Hz.
    pub rate_hz: f64,
    /// The lever arms of the centroid transformation (`[centroid]`).
    pub offsets: CentroidOffsets,
    /// The Langley washout's parameters (`[washout]`).
    pub washout: WashoutParams,
}

/// The parameters of the algorithm in use (by value, `Copy`: they travel through the
/// engine's control queue). Serialized as the algorithm's own parameters, untagged: the
/// Langley washout's are the `[washout]` keys, as `status` and `set-params` have them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum SelectedParams {
    /// [`Algorithm::Langley`].
    Langley(WashoutParams),
}

impl SelectedParams {
    /// The algorithm these parameters are for.
    pub fn algorithm(&self) -> Algorithm {
        match self {
            SelectedParams::Langley(_) => Algorithm::Langley,
        }
    }

    /// The Langley washout's parameters, if these are.
    pub fn langley(&self) -> Option<&WashoutParams> {
        match self {
            SelectedParams::Langley(p) => Some(p),
        }
    }

    /// The same algorithm's parameters read from `d` (e.g. a `set-params` patch merged over
    /// the parameters in use).
    pub fn same_algorithm_from<'de, D: Deserializer<'de>>(
        &self,
        d: D,
    ) -> Result<SelectedParams, D::Error> {
        match self {
            SelectedParams::Langley(_) => {
                WashoutParams::deserialize(d).map(SelectedParams::Langley)
            }
        }
    }

    /// The algorithm's own validation (rate-independent part).
    pub fn validate(&self) -> Result<(), SelectedParamsError> {
        match self {
            SelectedParams::Langley(p) => Ok(p.validate()?),
        }
    }
}

impl From<WashoutParams> for SelectedParams {
    fn from(p: WashoutParams) -> SelectedParams {
        SelectedParams::Langley(p)
    }
}

/// Why parameters were refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SelectedParamsError {
    /// The Langley washout's validation.
    #[error(transparent)]
    Langley(#[from] ParamsError),
    /// Parameters of another algorithm than the one running (it is chosen at start).
    #[error("parameters of the {given} algorithm given to the {running} algorithm")]
    OtherAlgorithm {
        running: Algorithm,
        given: Algorithm,
    },
}

/// The algorithm chosen by the configuration (see the module's doc), with a copy of its
/// parameters as [`SelectedParams`] (what [`Cueing::params`] lends).
#[derive(Debug, Clone)]
pub struct Selected {
    imp: Implementation,
    params: SelectedParams,
}

/// The shipped implementations, one variant each.
#[derive(Debug, Clone)]
pub enum Implementation {
    /// [`Algorithm::Langley`].
    Langley(LangleyWashout),
}

impl Selected {
    /// `algorithm`, at rest, built from its section of `setup`.
    pub fn new(algorithm: Algorithm, setup: &Setup<'_>) -> Result<Selected, SelectedParamsError> {
        Ok(match algorithm {
            Algorithm::Langley => Selected {
                imp: Implementation::Langley(LangleyWashout::new(
                    setup.geometry.clone(),
                    setup.washout,
                    setup.offsets,
                    setup.rate_hz,
                )?),
                params: SelectedParams::Langley(setup.washout),
            },
        })
    }

    /// The algorithm running.
    pub fn algorithm(&self) -> Algorithm {
        self.params.algorithm()
    }

    /// The implementation running.
    pub fn implementation(&self) -> &Implementation {
        &self.imp
    }
}

/// One step's output of the algorithm in use, its diagnostics included.
#[derive(Debug, Clone, Copy)]
pub enum SelectedOutput {
    /// [`Algorithm::Langley`].
    Langley(PipelineOutput),
}

impl SelectedOutput {
    /// The step as the record and fidelity tools read it: the Langley washout's whole output;
    /// for another algorithm its common view ([`common_record`]).
    #[inline]
    pub fn record(&self) -> PipelineOutput {
        match self {
            SelectedOutput::Langley(o) => *o,
        }
    }

    /// [`SelectedOutput::record`] lent to `f` instead of copied (the tuner's loop reads it
    /// once per step): for the Langley washout its own output, in place.
    #[inline]
    pub fn with_record<R>(&self, f: impl FnOnce(&PipelineOutput) -> R) -> R {
        match self {
            SelectedOutput::Langley(o) => f(o),
        }
    }
}

/// The common view of any algorithm's step in the Langley washout's record (pose, lengths,
/// felt cue, flags; the Langley-only diagnostics at zero): what a new algorithm's arm of
/// [`SelectedOutput::record`] returns unless it has more to show.
pub fn common_record<O: CueOutput>(o: &O) -> PipelineOutput {
    let f = o.flags();
    PipelineOutput {
        pose: *o.pose(),
        lengths_m: o.lengths_m().copied().unwrap_or_default(),
        felt: *o.felt(),
        flags: Flags {
            feasibility: f.limited,
            input_rejected: f.input_rejected,
            input_saturated: f.input_saturated,
            hold: f.hold,
            trim_converged: f.hold_settled,
            ..Flags::default()
        },
        ..PipelineOutput::default()
    }
}

impl CueOutput for SelectedOutput {
    #[inline]
    fn pose(&self) -> &Pose {
        match self {
            SelectedOutput::Langley(o) => o.pose(),
        }
    }

    #[inline]
    fn lengths_m(&self) -> Option<&[f64; 6]> {
        match self {
            SelectedOutput::Langley(o) => o.lengths_m(),
        }
    }

    #[inline]
    fn felt(&self) -> &FeltCue {
        match self {
            SelectedOutput::Langley(o) => o.felt(),
        }
    }

    #[inline]
    fn flags(&self) -> CueFlags {
        match self {
            SelectedOutput::Langley(o) => o.flags(),
        }
    }
}

impl Cueing for Selected {
    type Params = SelectedParams;
    type ParamsError = SelectedParamsError;
    type Output = SelectedOutput;

    #[inline]
    fn step(&mut self, input: &AircraftState) -> SelectedOutput {
        match &mut self.imp {
            Implementation::Langley(c) => SelectedOutput::Langley(Cueing::step(c, input)),
        }
    }

    fn reset(&mut self) {
        match &mut self.imp {
            Implementation::Langley(c) => Cueing::reset(c),
        }
    }

    fn set_hold(&mut self, hold: bool) {
        match &mut self.imp {
            Implementation::Langley(c) => Cueing::set_hold(c, hold),
        }
    }

    fn hold(&self) -> bool {
        match &self.imp {
            Implementation::Langley(c) => Cueing::hold(c),
        }
    }

    fn params(&self) -> &SelectedParams {
        &self.params
    }

    /// New parameters of the running algorithm (those of another one are refused).
    fn set_params(&mut self, params: SelectedParams) -> Result<(), SelectedParamsError> {
        match (&mut self.imp, params) {
            (Implementation::Langley(c), SelectedParams::Langley(p)) => {
                Cueing::set_params(c, p)?;
            }
        }
        self.params = params;
        Ok(())
    }

    fn rate_hz(&self) -> f64 {
        match &self.imp {
            Implementation::Langley(c) => Cueing::rate_hz(c),
        }
    }

    fn geometry(&self) -> &Geometry {
        match &self.imp {
            Implementation::Langley(c) => Cueing::geometry(c),
        }
    }

    fn leg_envelope(&self) -> LegEnvelope {
        match &self.imp {
            Implementation::Langley(c) => c.leg_envelope(),
        }
    }

    fn set_leg_envelope(&mut self, legs: LegEnvelope) {
        match &mut self.imp {
            Implementation::Langley(c) => c.set_leg_envelope(legs),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::G;

    fn setup(geometry: &Geometry, washout: WashoutParams) -> Setup<'_> {
        Setup {
            geometry,
            rate_hz: 500.0,
            offsets: CentroidOffsets::default(),
            washout,
        }
    }

    #[test]
    fn names_round_trip_and_an_unknown_one_is_none() {
        for a in Algorithm::ALL {
            assert_eq!(Algorithm::from_name(a.name()), Some(a));
            assert_eq!(a.to_string(), a.name());
        }
        assert_eq!(Algorithm::default(), Algorithm::Langley);
        assert_eq!(Algorithm::names(), "langley");
        assert_eq!(Algorithm::from_name("Langley"), None);
        assert_eq!(Algorithm::from_name("optimal"), None);
    }

    /// The dispatching implementation is the Langley washout to the bit, through doublets
    /// that bring the limits in, hold, a parameter change and a reset.
    #[test]
    fn the_selected_langley_washout_is_the_langley_washout_bit_for_bit() {
        let g = Geometry::langley_default();
        let p = WashoutParams::table_v();
        let mut sel = Selected::new(Algorithm::Langley, &setup(&g, p)).unwrap();
        let mut raw = LangleyWashout::new(g.clone(), p, CentroidOffsets::default(), 500.0).unwrap();
        assert_eq!(sel.algorithm(), Algorithm::Langley);
        assert!(matches!(sel.implementation(), Implementation::Langley(_)));
        let mut differ = 0;
        for k in 0..6000 {
            let t = k as f64 / 500.0;
            let sq = |period: f64| {
                if (t / period).fract() < 0.5 {
                    1.0
                } else {
                    -1.0
                }
            };
            let mut s = AircraftState::level();
            s.specific_force_mps2.x = 1.5 * sq(8.0);
            s.specific_force_mps2.y = 1.0 * sq(6.0);
            s.specific_force_mps2.z = -G + 1.0 * sq(5.0);
            s.rates_radps.z = 0.2 * sq(10.0);
            if k == 2000 {
                Cueing::set_hold(&mut sel, true);
                Cueing::set_hold(&mut raw, true);
            }
            if k == 2500 {
                let mut q = p;
                q.limit_factor = [2.0, 2.0, 3.0];
                Cueing::set_params(&mut sel, q.into()).unwrap();
                Cueing::set_params(&mut raw, q).unwrap();
                Cueing::set_hold(&mut sel, false);
                Cueing::set_hold(&mut raw, false);
            }
            if k == 5000 {
                Cueing::reset(&mut sel);
                Cueing::reset(&mut raw);
            }
            let (a, b) = (Cueing::step(&mut sel, &s), Cueing::step(&mut raw, &s));
            let a = a.record();
            differ += usize::from(
                a.pose != b.pose
                    || a.lengths_m != b.lengths_m
                    || a.felt != b.felt
                    || a.flags != b.flags
                    || a.tilt_rates_radps != b.tilt_rates_radps,
            );
        }
        assert_eq!(differ, 0);
        assert_eq!(Cueing::params(&sel).langley(), Some(Cueing::params(&raw)));
        assert_eq!(sel.leg_envelope(), raw.leg_envelope());
        assert_eq!(Cueing::rate_hz(&sel), 500.0);
    }

    #[test]
    fn refused_parameters_change_nothing_and_serialize_as_the_algorithms_own() {
        let g = Geometry::langley_default();
        let p = WashoutParams::table_v();
        let mut sel = Selected::new(Algorithm::Langley, &setup(&g, p)).unwrap();
        let mut bad = p;
        bad.low_pass_x.xi = f64::NAN;
        let e = Cueing::set_params(&mut sel, bad.into()).unwrap_err();
        assert!(matches!(e, SelectedParamsError::Langley(_)), "{e}");
        assert_eq!(e.to_string(), bad.validate().unwrap_err().to_string());
        assert_eq!(*Cueing::params(&sel), SelectedParams::Langley(p));
        assert!(SelectedParams::from(bad).validate().is_err());
        assert!(Selected::new(Algorithm::Langley, &setup(&g, bad)).is_err());

        // Untagged: the same document as the washout's parameters, read back as the
        // running algorithm's.
        let params = SelectedParams::Langley(WashoutParams::motiond_default());
        let text = toml::to_string(&params).unwrap();
        assert_eq!(
            text,
            toml::to_string(&WashoutParams::motiond_default()).unwrap()
        );
        let table: toml::Table = toml::from_str(&text).unwrap();
        let mut stray = table.clone();
        stray.insert("no_such_key".into(), toml::Value::Integer(1));
        let e = params
            .same_algorithm_from(toml::Value::Table(stray))
            .unwrap_err();
        assert!(e.to_string().contains("no_such_key"), "{e}");
        let again = params
            .same_algorithm_from(toml::Value::Table(table))
            .unwrap();
        assert_eq!(again, params);
        assert_eq!(again.algorithm(), Algorithm::Langley);
    }

    #[test]
    fn the_common_record_carries_the_common_view() {
        let g = Geometry::langley_default();
        let mut sel =
            Selected::new(Algorithm::Langley, &setup(&g, WashoutParams::table_v())).unwrap();
        let mut s = AircraftState::level();
        s.specific_force_mps2.x = 0.2 * G;
        for _ in 0..800 {
            Cueing::step(&mut sel, &s);
        }
        let out = Cueing::step(&mut sel, &s);
        let common = common_record(&out);
        assert_eq!(common.pose, *out.pose());
        assert_eq!(Some(&common.lengths_m), out.lengths_m());
        assert_eq!(common.felt, *out.felt());
        assert!(common.pose.theta > 0.01, "{}", common.pose.theta);
        assert_eq!(common.tilt_rates_radps, [0.0; 3]);
    }
}
