//! A coast out of a motion into a minimum-jerk ramp to a pose: the way an operator's park
//! leaves the cue ([`crate::supervisor`]) and the way the cue fade leaves it to neutral when
//! the host is lost or does something that is not flight ([`crate::engine`]).
//!
//! From the last two targets `p₁, p₂`, the motion coasts on at their velocity
//! `r = p₁ − p₂` (per tick, each component clamped to [`PARK_COAST_MAX_WAY`] over the time
//! constant `τ` ticks), decaying with `τ`, while a minimum-jerk ramp of `n` ticks takes it to
//! `to`: at tick `k` of the ramp
//!
//! `p(k) = lerp(p₁ + r·τ·(1 − e^(−(k+1)/τ)), to, s(k/n))`.
//!
//! The target's velocity runs on from the motion's and decays, instead of stopping in one
//! tick (a step the output limiter would have to take); the coast adds at most `|r|·τ` to
//! the way. It depends only on the targets before it, not on the washout or the host after.

use motiond_core::Pose;

use crate::supervisor::{min_jerk, PARK_COAST_MAX_WAY};

/// A coast into a ramp (see the module).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coast {
    from: Pose,
    rate: [f64; 6],
    to: Pose,
    start_tick: u64,
    ticks: u64,
    coast_ticks: u64,
}

impl Coast {
    /// Out of the motion whose last two targets are `last` and `before`, to `to` over
    /// `ticks` (≥ 1) starting at `start_tick` (its first target, one step of the coast from
    /// `last`), the coast's time constant `coast_ticks` (≥ 1). A non-finite difference
    /// coasts nowhere.
    pub fn out_of(
        last: Pose,
        before: Pose,
        to: Pose,
        start_tick: u64,
        ticks: u64,
        coast_ticks: u64,
    ) -> Coast {
        let (a, b) = (last.to_array(), before.to_array());
        let coast_ticks = coast_ticks.max(1);
        let tau = coast_ticks as f64;
        let rate = std::array::from_fn(|i| {
            let max = PARK_COAST_MAX_WAY[i] / tau;
            // A non-finite difference coasts nowhere (clamp keeps NaN).
            let d = a[i] - b[i];
            if d.is_finite() {
                d.clamp(-max, max)
            } else {
                0.0
            }
        });
        Coast {
            from: last,
            rate,
            to,
            start_tick,
            ticks: ticks.max(1),
            coast_ticks,
        }
    }

    /// The target at `tick` (the ramp's end from `start_tick + ticks` on).
    pub fn pose(&self, tick: u64) -> Pose {
        let (coasting, to, s) = self.ends(tick);
        lerp_pose(&coasting, &to, s)
    }

    /// What the target at `tick` blends: the coasting pose, the pose it ends on and the
    /// profile's value `s`; [`Coast::pose`] is `lerp(coasting, to, s)`.
    pub fn ends(&self, tick: u64) -> (Pose, Pose, f64) {
        let done = tick.saturating_sub(self.start_tick);
        let tau = self.coast_ticks as f64;
        let way = tau * (1.0 - (-((done + 1) as f64) / tau).exp());
        let f = self.from.to_array();
        let coasting = Pose::from_array(std::array::from_fn(|i| f[i] + self.rate[i] * way));
        (coasting, self.to, min_jerk(done as f64 / self.ticks as f64))
    }

    /// The part of the ramp still to go at `tick`, `1 − k/n` in `[0, 1]` (exactly 0 at its
    /// end).
    pub fn remaining(&self, tick: u64) -> f64 {
        let done = tick.saturating_sub(self.start_tick).min(self.ticks);
        1.0 - done as f64 / self.ticks as f64
    }

    /// Whether `tick` is the ramp's last or later.
    pub fn done(&self, tick: u64) -> bool {
        tick.saturating_sub(self.start_tick) >= self.ticks
    }

    /// The pose it ends on.
    pub fn to(&self) -> Pose {
        self.to
    }

    /// The tick from which its coast has decayed (three time constants after the start):
    /// from there on it is a ramp, which the output limiter follows as every ramp.
    pub fn coast_decayed_at(&self) -> u64 {
        self.start_tick + 3 * self.coast_ticks
    }
}

/// The pose `s` of the way from `a` to `b`, by component.
pub(crate) fn lerp_pose(a: &Pose, b: &Pose, s: f64) -> Pose {
    let (a, b) = (a.to_array(), b.to_array());
    Pose::from_array(std::array::from_fn(|i| a[i] + (b[i] - a[i]) * s))
}
