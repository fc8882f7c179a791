//! Configurations of the vehicle: which arms are folded, and whether the payload is held.
//!
//! Paper: `sec:contorl` (the three configurations), `sec:experiments` (grasping). A
//! [`FoldPattern`] is one flag per arm and describes any geometry; a [`Configuration`] is one of
//! the named, sustained configurations for which the vehicle file supplies a measured inertia.

/// One flag per arm: `true` when arm `i + 1` is folded (its propeller spins in reverse and its
/// thrust axis `z_{A_i}` is horizontal, pointing outward).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct FoldPattern(pub [bool; 4]);

impl FoldPattern {
    /// All four arms unfolded.
    pub const UNFOLDED: Self = Self([false; 4]);
    /// All four arms folded.
    pub const ALL_FOLDED: Self = Self([true; 4]);

    /// Whether arm `i` (0-based) is folded.
    #[inline]
    pub fn is_folded(&self, i: usize) -> bool {
        self.0[i]
    }

    /// Number of folded arms.
    pub fn folded_count(&self) -> usize {
        self.0.iter().filter(|f| **f).count()
    }
}

/// Direction a propeller spins in a sustained configuration.
///
/// Forward propellers produce thrust in `[0, f_max]`, reversed ones in `[f_min, 0]` (paper,
/// `sec:design`, powertrain: back-EMF ESCs do not cross zero in flight).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PropellerDirection {
    /// `f_i ≥ 0`, reaction torque coefficient `κ⁺`.
    Forward,
    /// `f_i ≤ 0`, reaction torque coefficient `κ⁻`.
    Reverse,
}

/// The sustained configurations the library models, each with its own measured inertia.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Configuration {
    /// All arms unfolded: a conventional quadcopter (`eq:unfoldedMmixer`).
    Unfolded,
    /// Arms 2 and 4 folded, the pair the paper analyses (`eq:twoArmsFoldedMixer`).
    TwoArmsFolded24,
    /// Arms 1 and 3 folded, the mirror image of [`Configuration::TwoArmsFolded24`].
    TwoArmsFolded13,
    /// All four arms folded (`eq:fourArmsFoldedMixer`); no thrust along `z_B`.
    FourArmsFolded,
    /// Arms 2 and 4 folded, holding the payload between the folded arms (`sec:experiments`).
    TwoArmsFolded24Payload,
}

impl Configuration {
    /// Every configuration, in a fixed order (the order of reports).
    pub const ALL: [Configuration; 5] = [
        Configuration::Unfolded,
        Configuration::TwoArmsFolded24,
        Configuration::TwoArmsFolded13,
        Configuration::FourArmsFolded,
        Configuration::TwoArmsFolded24Payload,
    ];

    /// The snake-case name used in files, JSON and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            Configuration::Unfolded => "unfolded",
            Configuration::TwoArmsFolded24 => "two_arms_folded_24",
            Configuration::TwoArmsFolded13 => "two_arms_folded_13",
            Configuration::FourArmsFolded => "four_arms_folded",
            Configuration::TwoArmsFolded24Payload => "two_arms_folded_24_payload",
        }
    }

    /// Parses [`Configuration::name`].
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == name)
    }

    /// Index into [`Configuration::ALL`].
    pub const fn index(self) -> usize {
        match self {
            Configuration::Unfolded => 0,
            Configuration::TwoArmsFolded24 => 1,
            Configuration::TwoArmsFolded13 => 2,
            Configuration::FourArmsFolded => 3,
            Configuration::TwoArmsFolded24Payload => 4,
        }
    }

    /// Which arms are folded.
    pub const fn fold_pattern(self) -> FoldPattern {
        match self {
            Configuration::Unfolded => FoldPattern::UNFOLDED,
            Configuration::TwoArmsFolded24 | Configuration::TwoArmsFolded24Payload => {
                FoldPattern([false, true, false, true])
            }
            Configuration::TwoArmsFolded13 => FoldPattern([true, false, true, false]),
            Configuration::FourArmsFolded => FoldPattern::ALL_FOLDED,
        }
    }

    /// Whether the payload is held.
    pub const fn holds_payload(self) -> bool {
        matches!(self, Configuration::TwoArmsFolded24Payload)
    }

    /// Whether the full mixer `M` must be invertible (every configuration that can hover).
    /// With four arms folded the first row of `M` is zero and only the torque rows are used.
    pub const fn requires_invertible_mixer(self) -> bool {
        !matches!(self, Configuration::FourArmsFolded)
    }

    /// Direction of propeller `i` (0-based): reversed exactly on the folded arms.
    pub fn propeller_direction(self, i: usize) -> PropellerDirection {
        if self.fold_pattern().is_folded(i) {
            PropellerDirection::Reverse
        } else {
            PropellerDirection::Forward
        }
    }
}

impl core::fmt::Display for Configuration {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_indices_match_the_all_order() {
        for (k, c) in Configuration::ALL.into_iter().enumerate() {
            assert_eq!(Configuration::from_name(c.name()), Some(c));
            assert_eq!(c.index(), k);
        }
        assert_eq!(Configuration::from_name("folded"), None);
    }

    #[test]
    fn fold_patterns_fold_the_named_arms() {
        assert_eq!(Configuration::Unfolded.fold_pattern().folded_count(), 0);
        assert_eq!(
            Configuration::TwoArmsFolded24.fold_pattern(),
            FoldPattern([false, true, false, true])
        );
        assert_eq!(
            Configuration::TwoArmsFolded13.fold_pattern(),
            FoldPattern([true, false, true, false])
        );
        assert_eq!(
            Configuration::FourArmsFolded.fold_pattern().folded_count(),
            4
        );
        assert!(Configuration::TwoArmsFolded24Payload.holds_payload());
        assert_eq!(
            Configuration::TwoArmsFolded24.propeller_direction(1),
            PropellerDirection::Reverse
        );
        assert_eq!(
            Configuration::TwoArmsFolded24.propeller_direction(0),
            PropellerDirection::Forward
        );
    }
}
