//! The motiond state codes, shared by the driver command packet (one byte) and the control
//! socket (a lowercase name).

use serde::{Deserialize, Serialize};

/// The safety state of the daemon (issue 5: Parked → Engaging → Engaged ⇄ Hold → Parking →
/// Parked; Fault latched until reset).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MotionState {
    /// At rest on the park position. Code 0.
    #[default]
    Parked,
    /// Rising smoothly from park to neutral. Code 1.
    Engaging,
    /// Following the washout. Code 2.
    Engaged,
    /// The seed's trim mode: cues held. Code 3.
    Hold,
    /// Returning smoothly to park. Code 4.
    Parking,
    /// Latched fault; the base is parked under control. Code 5.
    Fault,
    /// Not known to be on the park position: waiting for the driver's first feedback (no
    /// command is sent), or at rest where the base was found away from park (at start-up, or
    /// when feedback came back after a loss). Only `park` or `engage` moves it. Code 6.
    Unparked,
}

impl MotionState {
    /// Every state, in code order.
    pub const ALL: [MotionState; 7] = [
        MotionState::Parked,
        MotionState::Engaging,
        MotionState::Engaged,
        MotionState::Hold,
        MotionState::Parking,
        MotionState::Fault,
        MotionState::Unparked,
    ];

    /// The one-byte code of the driver command packet.
    pub fn code(self) -> u8 {
        self as u8
    }

    /// The state of a code, `None` for an undefined code.
    pub fn from_code(code: u8) -> Option<MotionState> {
        MotionState::ALL.get(usize::from(code)).copied()
    }

    /// The lowercase name used in JSON and logs.
    pub fn name(self) -> &'static str {
        match self {
            MotionState::Parked => "parked",
            MotionState::Engaging => "engaging",
            MotionState::Engaged => "engaged",
            MotionState::Hold => "hold",
            MotionState::Parking => "parking",
            MotionState::Fault => "fault",
            MotionState::Unparked => "unparked",
        }
    }
}

impl std::fmt::Display for MotionState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_and_names() {
        for (i, s) in MotionState::ALL.iter().enumerate() {
            assert_eq!(usize::from(s.code()), i);
            assert_eq!(MotionState::from_code(s.code()), Some(*s));
            assert_eq!(
                serde_json::to_string(s).unwrap(),
                format!("\"{}\"", s.name())
            );
        }
        assert_eq!(MotionState::from_code(7), None);
    }
}
