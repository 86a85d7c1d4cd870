//! The research's own Figure 2 scale (`docs/spec/algorithms.md` §7.1–7.2, quirks §9.21–23),
//! beside this project's maximum-likelihood fit, so that a population can be put on the
//! paper's numbers:
//!
//! * the 28 fixed teams are rated in a **keepout-5** tournament (the Pyquaticus default the
//!   research's tournament script ran with, whatever game the run used), by the research's fit:
//!   Adam (lr 10⁻², one step per sweep) on the squared error between `σ(e_A − e_B)` and each
//!   match-up's empirical score, at most 1000 sweeps, stopping once the mean change is below
//!   10⁻³ classic points after 10 sweeps (`berteam_arena::ratings::research_fit`);
//! * each team of the population plays one game per fixed team **always as blue**, and is
//!   rated by the online step `e += 0.1 · (S − σ(e − e_opp))` swept over its games until
//!   nothing changes (at most 1000 passes, `berteam_arena::ratings::online_rating`).
//!
//! Choices where the research is silent or broken: the fixed-team tournament is this
//! project's round robin (every ordered pairing, `fixed_samples` games each: the research's
//! script replays its first match from the second call on, §9.21); self-pairings are left out
//! of the fit; a team's online rating starts at 0 (the fixed teams' centre).

use serde::{Deserialize, Serialize};

/// How the analysis rates the population's teams.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scoring {
    /// This project's: Bradley–Terry MLE of the fixed teams in the run's game, each team's
    /// maximum-likelihood rating against them, the team's side drawn per game.
    #[default]
    Mle,
    /// The research's scale (this module).
    Research,
}

impl Scoring {
    /// Its name on the command line (`--scoring mle|research`).
    pub fn slug(self) -> &'static str {
        match self {
            Scoring::Mle => "mle",
            Scoring::Research => "research",
        }
    }
}
