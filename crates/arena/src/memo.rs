//! Games of fixed agents played once: a game whose seats are all deterministic agents
//! ([`FixedAgent::is_deterministic`]) starts from the game's fixed start and draws nothing,
//! so it always plays out the same. [`GameMemo`] keeps such games' results by their seats and
//! plays a round's other games as [`play_round`](crate::play_round) would: the same results,
//! in less time when teams repeat (BERTeam's training games among the seven fixed agents).

use std::collections::HashMap;

use mctf::{CtfConfig, FixedAgent, GameError, GameOptions, GameResult};

use crate::runner::play_keyed;
use crate::seed::Seed;

/// The most results a memo keeps (a few hundred MiB; 2v2's 1,296 match-ups are far below):
/// past it, new deterministic games are played each time, as without a memo.
pub const MAX_KEPT: usize = 1 << 20;

/// The results of the deterministic games of one game setting, by their seats (blue then
/// red, research indices).
#[derive(Debug, Clone)]
pub struct GameMemo {
    config: CtfConfig,
    options: GameOptions,
    results: HashMap<Vec<u8>, GameResult>,
}

/// Where a round's game finds its result.
enum Source {
    /// The `i`-th game played in this round.
    Played(usize),
    /// A repeat of the `i`-th game played in this round.
    Repeat(usize),
    /// The memo's result.
    Memo(GameResult),
}

impl GameMemo {
    /// An empty memo for games of `config` played with `options`.
    pub fn new(config: CtfConfig, options: GameOptions) -> Self {
        Self {
            config,
            options,
            results: HashMap::new(),
        }
    }

    /// Deterministic games whose results are kept.
    pub fn len(&self) -> usize {
        self.results.len()
    }

    /// Whether no result is kept yet.
    pub fn is_empty(&self) -> bool {
        self.results.is_empty()
    }

    /// Plays a round: game `g` seats `games[g]` (blue then red). Its result equals
    /// `play_round`'s with `seed` and `first_key`: a game with a random agent is played on
    /// `seed.rng(first_key + g)`; a deterministic one is played once per memo and its result
    /// reused. `on_game` is called once per game of the round, played or reused.
    pub fn play_round(
        &mut self,
        games: &[Vec<FixedAgent>],
        seed: Seed,
        first_key: u64,
        on_game: &(dyn Fn() + Sync),
    ) -> Result<Vec<GameResult>, GameError> {
        let mut to_play = Vec::new();
        let mut new_seats: HashMap<Vec<u8>, usize> = HashMap::new();
        let mut sources = Vec::with_capacity(games.len());
        for (g, seats) in games.iter().enumerate() {
            let key: Vec<u8> = seats.iter().map(|a| a.index()).collect();
            if seats.iter().all(|a| a.is_deterministic()) {
                if let Some(result) = self.results.get(&key) {
                    sources.push(Source::Memo(result.clone()));
                    continue;
                }
                if let Some(&i) = new_seats.get(&key) {
                    sources.push(Source::Repeat(i));
                    continue;
                }
                new_seats.insert(key, to_play.len());
            }
            sources.push(Source::Played(to_play.len()));
            let policies: Vec<_> = seats.iter().map(|a| a.policy(&self.config)).collect();
            to_play.push((first_key + g as u64, policies));
        }
        let played = play_keyed(&self.config, self.options, to_play, seed, on_game)?;
        for (key, i) in new_seats {
            if self.results.len() < MAX_KEPT {
                self.results.insert(key, played[i].0.clone());
            }
        }
        Ok(sources
            .into_iter()
            .map(|source| match source {
                Source::Played(i) => played[i].0.clone(),
                Source::Repeat(i) => {
                    on_game();
                    played[i].0.clone()
                }
                Source::Memo(result) => {
                    on_game();
                    result
                }
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::{AtomicUsize, Ordering};

    use super::*;
    use crate::play_round;

    fn agents(ids: &[u8]) -> Vec<FixedAgent> {
        ids.iter()
            .map(|&i| FixedAgent::from_index(i).unwrap())
            .collect()
    }

    #[test]
    fn a_memo_round_equals_the_plain_round_and_reuses_repeated_games() {
        let cfg = CtfConfig::default();
        let rounds = [
            vec![
                agents(&[2, 5, 0, 3]),
                agents(&[6, 2, 6, 5]),
                agents(&[2, 5, 0, 3]),
            ],
            vec![
                agents(&[6, 2, 6, 5]),
                agents(&[2, 5, 0, 3]),
                agents(&[1, 1, 4, 2]),
            ],
        ];
        let mut memo = GameMemo::new(cfg.clone(), GameOptions::default());
        let calls = AtomicUsize::new(0);
        for (r, games) in rounds.iter().enumerate() {
            let first_key = 10 * r as u64;
            let on_game = || {
                calls.fetch_add(1, Ordering::Relaxed);
            };
            let got = memo
                .play_round(games, Seed(7), first_key, &on_game)
                .unwrap();
            let seats = games
                .iter()
                .map(|g| g.iter().map(|a| a.policy(&cfg)).collect::<Vec<_>>())
                .collect();
            let plain = play_round(
                &cfg,
                GameOptions::default(),
                seats,
                Seed(7),
                first_key,
                &|| {},
            )
            .unwrap();
            let plain: Vec<_> = plain.into_iter().map(|(result, _)| result).collect();
            assert_eq!(got, plain);
        }
        // Two distinct deterministic games kept; every game counted once.
        assert_eq!(memo.len(), 2);
        assert_eq!(calls.load(Ordering::Relaxed), 6);
    }

    #[test]
    fn deterministic_games_do_not_depend_on_the_generator() {
        let cfg = CtfConfig::default();
        for blue in 0..6u8 {
            let seats = agents(&[blue, 5 - blue, (blue + 2) % 6, 3]);
            let results: Vec<_> = [1u64, 2]
                .iter()
                .map(|&s| {
                    let policies = vec![seats.iter().map(|a| a.policy(&cfg)).collect()];
                    play_round(&cfg, GameOptions::default(), policies, Seed(s), 0, &|| {})
                        .unwrap()
                        .remove(0)
                        .0
                })
                .collect();
            assert_eq!(results[0], results[1], "seats {seats:?}");
        }
    }
}
