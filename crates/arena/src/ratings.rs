//! Ratings from game results: a maximum-likelihood Bradley–Terry fit reported on the classic
//! Elo scale, and the online Elo update.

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
    // Pair counts, symmetric, as a dense matrix: the populations rated here are small.
    let mut count = vec![0.0; n * n];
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
        count[g.a * n + g.b] += 1.0;
        count[g.b * n + g.a] += 1.0;
    }
    let mut p = vec![1.0; n];
    for _ in 0..options.max_iterations {
        let mut next: Vec<f64> = (0..n)
            .map(|i| {
                let mut denom = options.prior_games / (p[i] + 1.0);
                for j in 0..n {
                    let c = count[i * n + j];
                    if c > 0.0 {
                        denom += c / (p[i] + p[j]);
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
