//! The research's own Figure 2 scale (`docs/spec/algorithms.md` §7.1–7.2, quirks §9.21–23),
//! beside this project's maximum-likelihood fit, so that a population can be put on the
//! paper's numbers:
//!
//! * the 28 fixed teams are rated in a **keepout-5** tournament (the Pyquaticus default the
//!   research's tournament script ran with, whatever game the run used), by the research's fit:
//!   Adam (lr 10⁻², one step per sweep) on the squared error between `σ(e_A − e_B)` and each
//!   match-up's empirical score, at most 1000 sweeps, stopping once the mean change is below
//!   10⁻³ classic points after 10 sweeps ([`fit_fixed_teams`]);
//! * each team of the population plays one game per fixed team **always as blue**, and is
//!   rated by the online step `e += 0.1 · (S − σ(e − e_opp))` swept over its games until
//!   nothing changes (at most 1000 passes, [`online_rating`]).
//!
//! Choices where the research is silent or broken: the fixed-team tournament is this
//! project's round robin (every ordered pairing, `fixed_samples` games each: the research's
//! script replays its first match from the second call on, §9.21); self-pairings are left out
//! of the fit; a team's online rating starts at 0 (the fixed teams' centre).

use serde::{Deserialize, Serialize};

/// Classic points per scaled unit: `400 / ln 10`.
const CLASSIC: f64 = 400.0 / std::f64::consts::LN_10;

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

/// One match-up of the fixed teams' fit: teams `a` and `b` and `a`'s mean score.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MatchUp {
    /// First team.
    pub a: usize,
    /// Second team.
    pub b: usize,
    /// `a`'s mean score over their games (a tie counts ½).
    pub score: f64,
}

fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

/// The research's fit of `n` teams from their match-ups: classic ratings (1000 = scaled 0).
pub fn fit_fixed_teams(n: usize, matchups: &[MatchUp]) -> Vec<f64> {
    let (lr, b1, b2, eps) = (1e-2, 0.9, 0.999, 1e-8);
    let mut e = vec![0.0f64; n];
    let (mut m, mut v) = (vec![0.0f64; n], vec![0.0f64; n]);
    for sweep in 1..=1000 {
        let mut grad = vec![0.0f64; n];
        for u in matchups {
            let p = sigmoid(e[u.a] - e[u.b]);
            let g = 2.0 * (p - u.score) * p * (1.0 - p);
            grad[u.a] += g;
            grad[u.b] -= g;
        }
        let mut change = 0.0;
        for i in 0..n {
            m[i] = b1 * m[i] + (1.0 - b1) * grad[i];
            v[i] = b2 * v[i] + (1.0 - b2) * grad[i] * grad[i];
            let m_hat = m[i] / (1.0 - b1.powi(sweep));
            let v_hat = v[i] / (1.0 - b2.powi(sweep));
            let step = lr * m_hat / (v_hat.sqrt() + eps);
            e[i] -= step;
            change += step.abs();
        }
        if sweep > 10 && CLASSIC * change / (n.max(1) as f64) < 1e-3 {
            break;
        }
    }
    e.iter().map(|x| CLASSIC * x + 1000.0).collect()
}

/// The research's online rating of one team from its games `(opponent's classic rating,
/// score)`: steps of 0.1 on the scaled scale, swept over the games in order until a pass
/// changes nothing (at most 1000 passes). Classic points.
pub fn online_rating(games: &[(f64, f64)]) -> f64 {
    let mut e = 0.0f64;
    for _ in 0..1000 {
        let before = e;
        for &(opp, s) in games {
            e += 0.1 * (s - sigmoid(e - (opp - 1000.0) / CLASSIC));
        }
        if e == before {
            break;
        }
    }
    CLASSIC * e + 1000.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fit_orders_teams_by_their_scores_and_centres_on_1000() {
        // Team 0 beats 1 three games in four, 1 beats 2 likewise, 0 beats 2 nine in ten.
        let m = |a, b, score| MatchUp { a, b, score };
        let r = fit_fixed_teams(3, &[m(0, 1, 0.75), m(1, 2, 0.75), m(0, 2, 0.9)]);
        assert!(r[0] > r[1] && r[1] > r[2], "{r:?}");
        let mean = r.iter().sum::<f64>() / 3.0;
        assert!((mean - 1000.0).abs() < 20.0, "near the start: {mean}");
        // An even record leaves everyone where they started.
        let even = fit_fixed_teams(2, &[m(0, 1, 0.5)]);
        assert_eq!(even, vec![1000.0, 1000.0]);
    }

    #[test]
    fn ties_against_a_field_rate_near_its_centre_and_wins_above() {
        let field = [900.0, 950.0, 1000.0, 1050.0, 1100.0];
        let ties: Vec<(f64, f64)> = field.iter().map(|&o| (o, 0.5)).collect();
        let r = online_rating(&ties);
        assert!(
            (r - 1000.0).abs() < 5.0,
            "all ties sit at the field's centre: {r}"
        );
        let mut one_win = ties.clone();
        one_win[0].1 = 1.0;
        assert!(online_rating(&one_win) > r + 10.0);
    }
}
