//! Ratings from game results, every fit of the project in one place, all on the classic Elo
//! scale: the maximum-likelihood Bradley–Terry fit of a field ([`bradley_terry`]), one team's
//! maximum-likelihood rating against opponents of known rating ([`fit_against_known`]), a
//! field's maximum-likelihood ratings where some opponents' ratings are known
//! ([`fit_with_known`], Table 2's algorithm Elo), the
//! research's own fits for the paper's scale ([`research_fit`], [`online_rating`]) and the
//! online Elo update ([`elo_update`]).

use thiserror::Error;

/// One game between two rated entities, from the first one's viewpoint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pairing {
    /// First entity.
    pub a: usize,
    /// Second entity.
    pub b: usize,
    /// `a`'s score: 1 win, 0.5 tie, 0 loss.
    pub score: f64,
}

/// Why a fit was refused.
#[derive(Debug, Error, PartialEq)]
pub enum RatingError {
    /// A pairing names an entity outside `0..n`.
    #[error("pairing names entity {0}, but only {1} entities are rated")]
    UnknownEntity(usize, usize),
    /// A score outside [0, 1].
    #[error("a game score must be in [0, 1], got {0}")]
    BadScore(f64),
}

/// Options of [`bradley_terry`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BradleyTerryOptions {
    /// Virtual tied games of every entity against an average opponent. Keeps ratings finite for
    /// entities that never (or always) win; 1 game barely moves the others. Default 1.
    pub prior_games: f64,
    /// Stop when no strength changes by more than this factor. Default 1e-12.
    pub tolerance: f64,
    /// Iteration limit. Default 100 000.
    pub max_iterations: usize,
}

impl Default for BradleyTerryOptions {
    fn default() -> Self {
        Self {
            prior_games: 1.0,
            tolerance: 1e-12,
            max_iterations: 100_000,
        }
    }
}

/// Maximum-likelihood Bradley–Terry ratings, `P(a beats b) = 1 / (1 + 10^((R_b − R_a)/400))`,
/// with ties counted as half a win for each side, shifted so the mean rating is 1000.
/// Fitted with Hunter's MM algorithm (monotone, converges to the MLE).
pub fn bradley_terry(
    n: usize,
    games: &[Pairing],
    options: BradleyTerryOptions,
) -> Result<Vec<f64>, RatingError> {
    let mut wins = vec![0.5 * options.prior_games; n];
    // Each entity's opponents with their game counts, in ascending order: the sums below
    // then run over the same terms in the same order as over a dense matrix, without its
    // n² cost for the thousand-team fields of the in-population ratings.
    let mut pairs: Vec<(usize, usize)> = Vec::with_capacity(2 * games.len());
    for g in games {
        for e in [g.a, g.b] {
            if e >= n {
                return Err(RatingError::UnknownEntity(e, n));
            }
        }
        if !(0.0..=1.0).contains(&g.score) {
            return Err(RatingError::BadScore(g.score));
        }
        wins[g.a] += g.score;
        wins[g.b] += 1.0 - g.score;
        pairs.push((g.a, g.b));
        pairs.push((g.b, g.a));
    }
    pairs.sort_unstable();
    let mut opponents: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    for (i, j) in pairs {
        match opponents[i].last_mut() {
            Some((last, c)) if *last == j => *c += 1.0,
            _ => opponents[i].push((j, 1.0)),
        }
    }
    let mut p = vec![1.0; n];
    for _ in 0..options.max_iterations {
        let mut next: Vec<f64> = (0..n)
            .map(|i| {
                let mut denom = options.prior_games / (p[i] + 1.0);
                for &(j, c) in &opponents[i] {
                    denom += c / (p[i] + p[j]);
                }
                wins[i] / denom
            })
            .collect();
        let log_mean = next.iter().map(|v| v.ln()).sum::<f64>() / n as f64;
        next.iter_mut().for_each(|v| *v /= log_mean.exp());
        let change = next
            .iter()
            .zip(&p)
            .map(|(a, b)| (a / b).ln().abs())
            .fold(0.0, f64::max);
        p = next;
        if change < options.tolerance {
            break;
        }
    }
    let elo: Vec<f64> = p.iter().map(|v| 400.0 * v.log10()).collect();
    let mean = elo.iter().sum::<f64>() / n.max(1) as f64;
    Ok(elo.iter().map(|e| e - mean + 1000.0).collect())
}

/// Expected score of a player rated `a` against one rated `b` (classic Elo).
pub fn elo_expected(a: f64, b: f64) -> f64 {
    1.0 / (1.0 + 10f64.powf((b - a) / 400.0))
}

/// The classic Elo update: the new rating after scoring `score` against an opponent with
/// expected score `expected`, with step size `k`.
pub fn elo_update(rating: f64, expected: f64, score: f64, k: f64) -> f64 {
    rating + k * (score - expected)
}

/// Classic points per scaled unit (`P(a beats b) = σ(e_a − e_b)`): `400 / ln 10`.
const CLASSIC: f64 = 400.0 / std::f64::consts::LN_10;

/// Maximum-likelihood classic Elo of one team from its scores against opponents of known
/// rating, with one virtual tie against a 1000-rated team (keeps all-win or all-loss records
/// finite). Newton's method on the concave log-likelihood.
pub fn fit_against_known(games: &[(f64, f64)]) -> f64 {
    let c = std::f64::consts::LN_10 / 400.0;
    let prior = (1000.0, 0.5);
    let mut r: f64 = 1000.0;
    for _ in 0..200 {
        let (mut grad, mut hess) = (0.0, 0.0);
        for &(opp, s) in games.iter().chain(std::iter::once(&prior)) {
            let p = 1.0 / (1.0 + (c * (opp - r)).exp());
            grad += c * (s - p);
            hess += c * c * p * (1.0 - p);
        }
        let step = (grad / hess).clamp(-400.0, 400.0);
        r += step;
        if step.abs() < 1e-9 {
            break;
        }
    }
    r
}

/// Who an entity's [`Record`] is against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rival {
    /// Another entity being fitted (its index).
    Entity(usize),
    /// An opponent of known classic Elo, held fixed.
    Known(f64),
}

/// An entity's scores (1, ½, 0) in its games against one rival.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Record<'a> {
    /// The entity.
    pub entity: usize,
    /// Its rival.
    pub rival: Rival,
    /// The entity's score in each game.
    pub scores: &'a [f64],
}

/// Maximum-likelihood classic Elos of `n` entities from their records against each other and
/// against opponents of known rating, by cyclic Newton steps on the concave log-likelihood
/// (each entity also holds one virtual tie against a 1000-rated team, so all-win or all-loss
/// records stay finite).
pub fn fit_with_known(n: usize, records: &[Record<'_>]) -> Vec<f64> {
    let c = std::f64::consts::LN_10 / 400.0;
    let mut r = vec![1000.0; n];
    for _ in 0..500 {
        let mut largest = 0.0f64;
        for i in 0..n {
            let (mut grad, mut hess) = (0.0, 0.0);
            let mut add = |opp: f64, s: f64| {
                let p = 1.0 / (1.0 + (c * (opp - r[i])).exp());
                grad += c * (s - p);
                hess += c * c * p * (1.0 - p);
            };
            add(1000.0, 0.5);
            for m in records {
                let opp = match m.rival {
                    Rival::Known(elo) => elo,
                    Rival::Entity(b) => r[b],
                };
                if m.entity == i {
                    m.scores.iter().for_each(|&s| add(opp, s));
                } else if m.rival == Rival::Entity(i) {
                    let a = r[m.entity];
                    m.scores.iter().for_each(|&s| add(a, 1.0 - s));
                }
            }
            let step = (grad / hess).clamp(-400.0, 400.0);
            r[i] += step;
            largest = largest.max(step.abs());
        }
        if largest < 1e-9 {
            break;
        }
    }
    r
}

/// The logistic function.
fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

/// The research's fit of `n` teams (BERTeam's `pyquaticus_n_member_fixed_tournament.py`):
/// Adam (lr 10⁻², one step per sweep) on the squared error between `σ(e_a − e_b)` and each
/// match-up's mean score (`Pairing::score`, a tie ½), from 0, at most 1000 sweeps, stopping
/// once the mean change is below 10⁻³ classic points after 10 sweeps. Classic ratings
/// (1000 = scaled 0); Adam's per-entity scaling does not keep the mean at 1000.
pub fn research_fit(n: usize, matchups: &[Pairing]) -> Vec<f64> {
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
/// score)` (BERTeam's `find_true_elos.py`): from 0, steps `e += 0.1 · (S − σ(e − e_opp))` on
/// the scaled scale, swept over the games in order until a pass changes nothing (at most
/// 1000 passes). Classic points.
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

    /// The MM iteration over a dense matrix of pair counts, as `bradley_terry` was first
    /// written: the sparse one must give the same bits.
    fn dense_bradley_terry(n: usize, games: &[Pairing], o: BradleyTerryOptions) -> Vec<f64> {
        let mut wins = vec![0.5 * o.prior_games; n];
        let mut count = vec![0.0; n * n];
        for g in games {
            wins[g.a] += g.score;
            wins[g.b] += 1.0 - g.score;
            count[g.a * n + g.b] += 1.0;
            count[g.b * n + g.a] += 1.0;
        }
        let mut p = vec![1.0; n];
        for _ in 0..o.max_iterations {
            let mut next: Vec<f64> = (0..n)
                .map(|i| {
                    let mut denom = o.prior_games / (p[i] + 1.0);
                    for j in 0..n {
                        if count[i * n + j] > 0.0 {
                            denom += count[i * n + j] / (p[i] + p[j]);
                        }
                    }
                    wins[i] / denom
                })
                .collect();
            let log_mean = next.iter().map(|v| v.ln()).sum::<f64>() / n as f64;
            next.iter_mut().for_each(|v| *v /= log_mean.exp());
            let change = next
                .iter()
                .zip(&p)
                .map(|(a, b)| (a / b).ln().abs())
                .fold(0.0, f64::max);
            p = next;
            if change < o.tolerance {
                break;
            }
        }
        let elo: Vec<f64> = p.iter().map(|v| 400.0 * v.log10()).collect();
        let mean = elo.iter().sum::<f64>() / n as f64;
        elo.iter().map(|e| e - mean + 1000.0).collect()
    }

    #[test]
    fn the_sparse_fit_gives_the_dense_fits_bits() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let n = 40;
        // Repeated pairings, self-pairings, ties and entities that never play.
        let games: Vec<Pairing> = (0..600)
            .map(|_| Pairing {
                a: rng.random_range(0..n - 3),
                b: rng.random_range(0..n - 3),
                score: [0.0, 0.5, 1.0][rng.random_range(0..3)],
            })
            .collect();
        let o = BradleyTerryOptions::default();
        let sparse = bradley_terry(n, &games, o).unwrap();
        assert_eq!(sparse, dense_bradley_terry(n, &games, o));
        assert!(sparse.iter().all(|e| e.is_finite()));
    }

    #[test]
    fn the_field_fit_recovers_known_strengths() {
        // Entity 0 wins 3 in 4 against a 1000 team (expected: about +190, less the pull of
        // the virtual tie); entity 1 wins 1 in 4 against entity 0.
        let scores = |wins: usize, games: usize| -> Vec<f64> {
            (0..games).map(|g| (g < wins) as u8 as f64).collect()
        };
        let (against_known, against_0) = (scores(300, 400), scores(100, 400));
        let records = [
            Record {
                entity: 0,
                rival: Rival::Known(1000.0),
                scores: &against_known,
            },
            Record {
                entity: 1,
                rival: Rival::Entity(0),
                scores: &against_0,
            },
        ];
        let r = fit_with_known(2, &records);
        let logit = |p: f64| CLASSIC * (p / (1.0 - p)).ln();
        assert!((r[0] - (1000.0 + logit(0.75))).abs() < 5.0, "{r:?}");
        assert!((r[1] - (r[0] - logit(0.75))).abs() < 5.0, "{r:?}");
    }

    #[test]
    fn the_one_team_fit_recovers_a_known_rating() {
        // 3 wins in 4 against a 1000 team (plus the virtual tie): the MLE of 3.5/5 is
        // 1000 + 400·log10(3.5/1.5).
        let games = [(1000.0, 1.0), (1000.0, 1.0), (1000.0, 1.0), (1000.0, 0.0)];
        let r = fit_against_known(&games);
        assert!(
            (r - (1000.0 + 400.0 * (3.5f64 / 1.5).log10())).abs() < 1e-6,
            "{r}"
        );
        // Against opponents of different ratings, the likelihood's gradient is zero there.
        let games = [(900.0, 1.0), (1100.0, 0.5), (1200.0, 0.0), (800.0, 1.0)];
        let r = fit_against_known(&games);
        let c = std::f64::consts::LN_10 / 400.0;
        let grad: f64 = games
            .iter()
            .chain(std::iter::once(&(1000.0, 0.5)))
            .map(|&(o, s)| s - 1.0 / (1.0 + (c * (o - r)).exp()))
            .sum();
        assert!(grad.abs() < 1e-9, "{grad}");
        assert!(fit_against_known(&[(1000.0, 1.0); 50]).is_finite());
    }

    #[test]
    fn equal_records_give_equal_ratings() {
        let games = [
            Pairing {
                a: 0,
                b: 1,
                score: 1.0,
            },
            Pairing {
                a: 1,
                b: 0,
                score: 1.0,
            },
        ];
        let r = bradley_terry(2, &games, Default::default()).unwrap();
        assert!(
            (r[0] - 1000.0).abs() < 1e-9 && (r[1] - 1000.0).abs() < 1e-9,
            "{r:?}"
        );
    }

    #[test]
    fn fit_recovers_known_strengths() {
        // a beats b 3 times in 4: with no prior the MLE gap is 400·log10(3).
        let mut games = vec![
            Pairing {
                a: 0,
                b: 1,
                score: 1.0
            };
            3
        ];
        games.push(Pairing {
            a: 0,
            b: 1,
            score: 0.0,
        });
        let options = BradleyTerryOptions {
            prior_games: 0.0,
            ..Default::default()
        };
        let r = bradley_terry(2, &games, options).unwrap();
        assert!(((r[0] - r[1]) - 400.0 * 3f64.log10()).abs() < 1e-6, "{r:?}");
        assert!(((r[0] + r[1]) / 2.0 - 1000.0).abs() < 1e-9);
    }

    #[test]
    fn ties_count_half_and_prior_keeps_losers_finite() {
        let games = [
            Pairing {
                a: 0,
                b: 1,
                score: 0.5,
            },
            Pairing {
                a: 2,
                b: 0,
                score: 0.0,
            },
        ];
        let r = bradley_terry(3, &games, Default::default()).unwrap();
        assert!(r.iter().all(|v| v.is_finite()));
        assert!(r[0] > r[1] && r[1] > r[2], "{r:?}");
    }

    #[test]
    fn bad_input_is_refused() {
        let err = bradley_terry(
            2,
            &[Pairing {
                a: 0,
                b: 5,
                score: 1.0,
            }],
            Default::default(),
        );
        assert_eq!(err, Err(RatingError::UnknownEntity(5, 2)));
        let err = bradley_terry(
            2,
            &[Pairing {
                a: 0,
                b: 1,
                score: 2.0,
            }],
            Default::default(),
        );
        assert_eq!(err, Err(RatingError::BadScore(2.0)));
    }

    #[test]
    fn elo_update_moves_towards_the_result() {
        let e = elo_expected(1000.0, 1000.0);
        assert_eq!(e, 0.5);
        assert_eq!(elo_update(1000.0, e, 1.0, 32.0), 1016.0);
    }

    #[test]
    fn the_research_fit_orders_teams_by_their_scores() {
        // Team 0 beats 1 three games in four, 1 beats 2 likewise, 0 beats 2 nine in ten.
        let m = |a, b, score| Pairing { a, b, score };
        let r = research_fit(3, &[m(0, 1, 0.75), m(1, 2, 0.75), m(0, 2, 0.9)]);
        assert!(r[0] > r[1] && r[1] > r[2], "{r:?}");
        let mean = r.iter().sum::<f64>() / 3.0;
        assert!((mean - 1000.0).abs() < 20.0, "near the start: {mean}");
        // An even record leaves everyone where they started.
        let even = research_fit(2, &[m(0, 1, 0.5)]);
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
