//! The one game runner: a round of games played in parallel, each on its own generator, with
//! the seats handed back in game order (learners keep what they recorded).

use mctf::{play_game, CtfConfig, GameError, GameOptions, GameResult, Policy};
use rayon::prelude::*;

use crate::seed::Seed;

/// Plays one game with `seats[0..n]` blue and `seats[n..2n]` red.
pub fn play_seats<S: Policy>(
    config: &CtfConfig,
    seats: &mut [S],
    rng: &mut mctf::GameRng,
    options: GameOptions,
) -> Result<GameResult, GameError> {
    let mut refs: Vec<&mut dyn Policy> = seats.iter_mut().map(|s| s as &mut dyn Policy).collect();
    play_game(config, &mut refs, rng, options)
}

/// Plays every game of `games` (each a list of seats, blue then red) on rayon's pool; game `g`
/// draws from `seed.rng(first_key + g)`. Returns each game's result with its seats, in game
/// order, identical for any number of threads. `on_game` is called after each game.
pub fn play_round<S: Policy>(
    config: &CtfConfig,
    options: GameOptions,
    games: Vec<Vec<S>>,
    seed: Seed,
    first_key: u64,
    on_game: &(dyn Fn() + Sync),
) -> Result<Vec<(GameResult, Vec<S>)>, GameError> {
    let keyed = games
        .into_iter()
        .enumerate()
        .map(|(g, seats)| (first_key + g as u64, seats))
        .collect();
    play_keyed(config, options, keyed, seed, on_game)
}

/// [`play_round`] with each game's generator stream named: game `(key, seats)` draws from
/// `seed.rng(key)`.
pub(crate) fn play_keyed<S: Policy>(
    config: &CtfConfig,
    options: GameOptions,
    games: Vec<(u64, Vec<S>)>,
    seed: Seed,
    on_game: &(dyn Fn() + Sync),
) -> Result<Vec<(GameResult, Vec<S>)>, GameError> {
    games
        .into_par_iter()
        .map(|(key, mut seats)| {
            let result = play_seats(config, &mut seats, &mut seed.rng(key), options)?;
            on_game();
            Ok((result, seats))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use mctf::FixedAgent;

    #[test]
    fn a_round_equals_its_games_played_one_by_one() {
        let cfg = CtfConfig::default();
        let team = |ids: [usize; 4]| -> Vec<mctf::FixedPolicy> {
            ids.iter()
                .map(|&i| FixedAgent::ALL[i].policy(&cfg))
                .collect()
        };
        let games = vec![team([6, 2, 6, 5]), team([2, 2, 6, 6]), team([6, 6, 6, 6])];
        let round = play_round(
            &cfg,
            GameOptions::default(),
            games.clone(),
            Seed(4),
            10,
            &|| {},
        )
        .unwrap();
        for (g, (result, seats)) in round.iter().enumerate() {
            let mut alone = games[g].clone();
            let mut rng = Seed(4).rng(10 + g as u64);
            let expected = play_seats(&cfg, &mut alone, &mut rng, GameOptions::default()).unwrap();
            assert_eq!(*result, expected);
            assert_eq!(seats.len(), 4);
        }
    }
}
