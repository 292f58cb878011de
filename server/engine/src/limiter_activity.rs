//! How often the output limiter (the daemon's last line) changed a command, split by cause
//! (issue 12 item 1): in ordinary running the washout's feasibility stage keeps every
//! command inside the limiter's envelope, so there the count must stay 0; right after a
//! start of the engine or a stall of the fixed-rate thread the limiter legitimately acts
//! (its commands continue from where the legs are, the target has moved on).
//!
//! The window after a start or a stall: from the first tick after it until the limiter has
//! left [`SETTLED_TICKS`] consecutive commands unchanged (it has caught up with the target:
//! the catch-up ticks of a stall are covered), at most [`RECOVERY_WINDOW_S`]. A stall is a
//! wake-up more than [`STALL_PERIODS`] periods after the previous one, or grid ticks
//! skipped. A limiter still acting after the window counts as ordinary.

/// Longest window after a start or a stall, s (the limiter crosses the whole 0.6 m stroke of
/// the Langley base at 0.61 m/s in about a second; twice that).
pub const RECOVERY_WINDOW_S: f64 = 2.0;

/// The window closes after this many consecutive commands the limiter left unchanged.
pub const SETTLED_TICKS: u32 = 10;

/// A wake-up this many periods after the previous one is a stall.
pub const STALL_PERIODS: u64 = 2;

/// The counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LimiterCounts {
    /// Ticks the limiter changed a command outside the window after a start or a stall.
    pub acted_ticks: u64,
    /// Ticks the limiter changed a command inside that window.
    pub acted_after_stall_or_start_ticks: u64,
}

impl LimiterCounts {
    /// Every tick the limiter changed a command.
    pub fn total(&self) -> u64 {
        self.acted_ticks + self.acted_after_stall_or_start_ticks
    }
}

/// The counter and its window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimiterActivity {
    counts: LimiterCounts,
    window_ticks: u64,
    /// The window runs until this tick (exclusive), while the limiter has not caught up.
    window_end: Option<u64>,
    /// Consecutive unchanged commands inside the window.
    quiet: u32,
}

impl LimiterActivity {
    /// A counter whose window is at most `window_ticks` long; the window is open from the
    /// first tick (the start).
    pub fn new(window_ticks: u64) -> LimiterActivity {
        LimiterActivity {
            counts: LimiterCounts::default(),
            window_ticks: window_ticks.max(1),
            window_end: None,
            quiet: 0,
        }
    }

    /// The counts so far.
    pub fn counts(&self) -> LimiterCounts {
        self.counts
    }

    /// One tick at `tick`: `event` when it is the engine's first or follows a stall,
    /// `changed` when the limiter changed its command.
    pub fn record(&mut self, tick: u64, event: bool, changed: bool) {
        if event {
            self.window_end = Some(tick.saturating_add(self.window_ticks));
            self.quiet = 0;
        }
        let inside = self.window_end.is_some_and(|end| tick < end);
        self.quiet = if changed { 0 } else { self.quiet + 1 };
        if !inside || self.quiet >= SETTLED_TICKS {
            self.window_end = None;
        }
        match (changed, inside) {
            (true, true) => self.counts.acted_after_stall_or_start_ticks += 1,
            (true, false) => self.counts.acted_ticks += 1,
            (false, _) => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn acts_after_a_start_or_a_stall_count_apart_until_the_limiter_catches_up() {
        let mut a = LimiterActivity::new(1000);
        // The start: 30 limited ticks, then caught up.
        for k in 0..30 {
            a.record(k, k == 0, true);
        }
        // A few unchanged commands do not close the window yet (catch-up ticks).
        a.record(30, false, false);
        a.record(31, false, true);
        assert_eq!(a.counts().acted_after_stall_or_start_ticks, 31);
        for k in 32..42 {
            a.record(k, false, false);
        }
        // Ordinary running: a limited tick is an ordinary one.
        a.record(42, false, true);
        assert_eq!(a.counts().acted_ticks, 1);
        // A stall: 4 limited ticks inside its window.
        for k in 100..104 {
            a.record(k, k == 100, true);
        }
        for k in 104..114 {
            a.record(k, false, false);
        }
        a.record(114, false, true);
        assert_eq!(
            a.counts(),
            LimiterCounts {
                acted_ticks: 2,
                acted_after_stall_or_start_ticks: 35,
            }
        );
        assert_eq!(a.counts().total(), 37);
    }

    #[test]
    fn the_window_is_bounded() {
        let mut a = LimiterActivity::new(10);
        for k in 0..25 {
            a.record(k, k == 0, true);
        }
        assert_eq!(a.counts().acted_after_stall_or_start_ticks, 10);
        assert_eq!(a.counts().acted_ticks, 15);
        // A start with nothing to limit closes the window at once.
        let mut b = LimiterActivity::new(100);
        for k in 0..10 {
            b.record(k, k == 0, false);
        }
        b.record(10, false, true);
        assert_eq!(b.counts().acted_ticks, 1);
    }
}
