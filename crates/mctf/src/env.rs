//! The environment: reset, step and the game rules in the reference's order (spec §4).

use thiserror::Error;

use crate::action::Action;
use crate::config::{ConfigError, CtfConfig};
use crate::dynamics::{OutOfBounds, Player};
use crate::field::Field;
use crate::observation::{raw_observation, ObsNormalizer, Sightlines};
use crate::reward::{RewardFn, RewardParams};
use crate::score::Score;
use crate::team::{PlayerId, Team};

/// A flag: where it is and whether an opponent carries it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Flag {
    /// Current position (the carrier's while taken).
    pub pos: [f64; 2],
    /// Carried by an opponent.
    pub taken: bool,
}

/// How a game ended, if it has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Still being played.
    Running,
    /// A team reached `max_score` captures (PettingZoo `terminated`).
    Won(Team),
    /// `max_time` was reached (PettingZoo `truncated`).
    TimeUp,
}

/// Why a step was refused.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum StepError {
    /// The game is over; call `reset` first.
    #[error("the game is over: call reset() before stepping again")]
    GameOver,
    /// Not one action per player.
    #[error("expected one action per player ({expected}), got {got}")]
    ActionCount {
        /// Number of players.
        expected: usize,
        /// Number of actions given.
        got: usize,
    },
}

/// Marine Capture-the-Flag, headless, behaving step for step like Pyquaticus 847b.
///
/// Players `0..n` are blue, `n..2n` red. After [`reset`](Self::reset) and after every
/// [`step`](Self::step) each player's normalised observation is available from
/// [`observation`](Self::observation) and its reward from [`rewards`](Self::rewards).
#[derive(Debug, Clone)]
pub struct CtfEnv {
    cfg: CtfConfig,
    field: Field,
    normalizer: ObsNormalizer,
    players: Vec<Player>,
    flags: [Flag; 2],
    score: Score,
    /// The reference's `{blue,red}_team_flag_pickup` event flags, by team index.
    flag_pickup: [bool; 2],
    /// The reference's `{blue,red}_team_flag_capture`: true only on the capture step.
    flag_capture: [bool; 2],
    agent_oob: Vec<bool>,
    agent_captures: Vec<Option<usize>>,
    time: f64,
    steps: usize,
    status: Status,
    reward_fns: Vec<RewardFn>,
    reward_prev: Vec<Option<RewardParams>>,
    rewards: Vec<f64>,
    sight: Sightlines,
    obs: Vec<f32>,
}

impl CtfEnv {
    /// A new environment (already reset). The config is validated.
    pub fn new(cfg: CtfConfig) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let field = Field::new(&cfg);
        let normalizer = ObsNormalizer::new(&cfg, &field);
        let n = cfg.num_players();
        let players = (0..n)
            .map(|i| {
                let id = PlayerId(i);
                Player::new(
                    id.team(cfg.team_size),
                    field.start(id, cfg.team_size),
                    cfg.tagging_cooldown,
                )
            })
            .collect();
        let flags = [0, 1].map(|t| Flag {
            pos: field.flag_home[t],
            taken: false,
        });
        let obs = vec![0.0; n * normalizer.len()];
        let mut env = Self {
            field,
            normalizer,
            players,
            flags,
            score: Score::default(),
            flag_pickup: [false; 2],
            flag_capture: [false; 2],
            agent_oob: vec![false; n],
            agent_captures: vec![None; n],
            time: 0.0,
            steps: 0,
            status: Status::Running,
            reward_fns: vec![RewardFn::None; n],
            reward_prev: vec![None; n],
            rewards: vec![0.0; n],
            sight: Sightlines::default(),
            obs,
            cfg,
        };
        env.reset();
        Ok(env)
    }

    /// Sets every player's reward function (none by default, as in the fixed-policy runs).
    pub fn set_rewards(&mut self, reward: RewardFn) {
        self.reward_fns.fill(reward);
    }

    /// Sets one player's reward function.
    pub fn set_reward(&mut self, player: PlayerId, reward: RewardFn) {
        self.reward_fns[player.0] = reward;
    }

    /// Starts a new game. Like the reference, heading-PID memories and reward snapshots
    /// carry over from the previous game (quirk A5); build a new env for a fresh start.
    pub fn reset(&mut self) {
        for p in &mut self.players {
            p.reset(self.cfg.tagging_cooldown);
        }
        self.flags = [0, 1].map(|t| Flag {
            pos: self.field.flag_home[t],
            taken: false,
        });
        self.score = Score::default();
        self.flag_pickup = [false; 2];
        self.flag_capture = [false; 2];
        self.agent_oob.fill(false);
        self.agent_captures.fill(None);
        self.time = 0.0;
        self.steps = 0;
        self.status = Status::Running;
        self.rewards.fill(0.0);
        self.update_observations();
    }

    /// Advances the game by one env step (`sim_speedup_factor` substeps) with one action per
    /// player, applies the rules, and updates rewards and observations.
    pub fn step(&mut self, actions: &[Action]) -> Result<Status, StepError> {
        if self.status != Status::Running {
            return Err(StepError::GameOver);
        }
        if actions.len() != self.players.len() {
            return Err(StepError::ActionCount {
                expected: self.players.len(),
                got: actions.len(),
            });
        }
        let step_seconds = self.cfg.step_seconds();
        self.time += step_seconds;
        self.steps += 1;
        let full = self.cfg.tagging_cooldown;
        for p in &mut self.players {
            if p.tagging_cooldown != full {
                let recharged = p.tagging_cooldown + step_seconds;
                p.tagging_cooldown = if recharged < full { recharged } else { full };
            }
        }
        for _ in 0..self.cfg.sim_speedup_factor {
            for (i, &action) in actions.iter().enumerate() {
                self.move_player(i, action);
            }
        }
        self.check_pickups();
        self.check_tags();
        self.check_captures();
        if !self.cfg.teleport_on_tag {
            self.check_untags();
        }
        self.status = self.check_done();
        self.compute_rewards();
        self.update_observations();
        Ok(self.status)
    }

    fn move_player(&mut self, i: usize, action: Action) {
        let team = self.players[i].team;
        let home = self.field.flag_home[team.index()];
        let keepout = !self.flags[team.index()].taken;
        let player = &mut self.players[i];
        match player.substep(&self.cfg, action.command(), self.cfg.tau, home, keepout) {
            Ok(()) => {
                self.agent_oob[i] = false;
                if player.has_flag {
                    self.flags[team.other().index()].pos = player.pos;
                }
            }
            Err(OutOfBounds) => {
                if self.cfg.oob_counts_as_tag {
                    self.score.add_tag(team.other());
                }
                if player.has_flag {
                    let flag = team.other().index();
                    self.flags[flag] = Flag {
                        pos: self.field.flag_home[flag],
                        taken: false,
                    };
                    self.flag_pickup[team.index()] = false;
                }
                self.agent_oob[i] = true;
                if self.cfg.teleport_on_tag {
                    player.teleport_home();
                } else {
                    if self.cfg.tag_on_wall_collision {
                        player.is_tagged = true;
                    }
                    player.bounce();
                }
            }
        }
    }

    /// Spec §4.3. Upstream breaks out of the loop only after a red pickup (A9).
    fn check_pickups(&mut self) {
        for p in &mut self.players {
            let other = p.team.other().index();
            let free = !(p.has_flag || self.flags[other].taken || p.is_tagged);
            if free
                && crate::geometry::distance(p.pos, self.flags[other].pos) < self.cfg.catch_radius
            {
                p.has_flag = true;
                self.flags[other].taken = true;
                self.score.add_grab(p.team);
                self.flag_pickup[p.team.index()] = true;
                if p.team == Team::Red {
                    break;
                }
            }
        }
    }

    /// Spec §4.2: each eligible tagger tags the first eligible opponent within range.
    fn check_tags(&mut self) {
        if self.cfg.teleport_on_tag {
            for p in &mut self.players {
                p.is_tagged = false;
            }
        }
        self.agent_captures.fill(None);
        for i in 0..self.players.len() {
            let tagger = &self.players[i];
            if !(tagger.on_own_side
                && tagger.tagging_cooldown == self.cfg.tagging_cooldown
                && !tagger.is_tagged)
            {
                continue;
            }
            let (team, pos) = (tagger.team, tagger.pos);
            let target = self.players.iter().position(|q| {
                if q.is_tagged || q.on_own_side || q.team == team {
                    return false;
                }
                let d = crate::geometry::distance(pos, q.pos);
                d > 0.0 && d < self.cfg.catch_radius
            });
            if let Some(j) = target {
                self.tag(i, j);
            }
        }
    }

    fn tag(&mut self, tagger: usize, target: usize) {
        let team = self.players[tagger].team;
        self.score.add_tag(team);
        self.agent_captures[tagger] = Some(target);
        let q = &mut self.players[target];
        q.is_tagged = true;
        if self.cfg.teleport_on_tag {
            let home = self.field.flag_home[q.team.index()];
            let sign = if home[0] < self.field.scrimmage {
                1.0
            } else {
                -1.0
            };
            q.pos = [home[0] + sign * (self.cfg.flag_keepout + 0.1), home[1]];
            q.speed = crate::dynamics::Speed::f64(0.0);
            q.on_own_side = true;
        }
        if q.has_flag {
            self.flag_pickup[q.team.index()] = false;
            self.flags[team.index()] = Flag {
                pos: self.field.flag_home[team.index()],
                taken: false,
            };
            q.has_flag = false;
        }
        self.players[tagger].tagging_cooldown = 0.0;
    }

    /// Spec §4.4: the first carrier on its own side scores.
    fn check_captures(&mut self) {
        self.flag_capture = [false; 2];
        if let Some(p) = self
            .players
            .iter_mut()
            .find(|p| p.on_own_side && p.has_flag)
        {
            let team = p.team;
            self.flag_capture[team.index()] = true;
            self.score.add_capture(team);
            self.flag_pickup[team.index()] = false;
            p.has_flag = false;
            let flag = team.other().index();
            self.flags[flag] = Flag {
                pos: self.field.flag_home[flag],
                taken: false,
            };
        }
    }

    fn check_untags(&mut self) {
        for p in &mut self.players {
            let home = self.field.flag_home[p.team.index()];
            if crate::geometry::distance(p.pos, home) < self.cfg.untag_radius() && p.is_tagged {
                p.is_tagged = false;
            }
        }
    }

    fn check_done(&self) -> Status {
        let max = self.cfg.max_score;
        if self.score.red_captures >= max {
            Status::Won(Team::Red)
        } else if self.score.blue_captures >= max {
            Status::Won(Team::Blue)
        } else if self.time >= self.cfg.max_time {
            Status::TimeUp
        } else {
            Status::Running
        }
    }

    fn reward_params(&self, i: usize) -> RewardParams {
        let team = self.players[i].team.index();
        let carriers = self
            .players
            .iter()
            .enumerate()
            .fold(0u64, |m, (k, p)| m | (u64::from(p.has_flag) << k));
        RewardParams {
            team_flag_pickup: self.flag_pickup[team],
            team_flag_capture: self.flag_capture[team],
            opponent_flag_pickup: self.flag_pickup[1 - team],
            opponent_flag_capture: self.flag_capture[1 - team],
            has_flag: self.players[i].has_flag,
            tagged: self.players[i].is_tagged,
            tagged_player: self.agent_captures[i],
            out_of_bounds: self.agent_oob[i],
            carriers,
        }
    }

    fn compute_rewards(&mut self) {
        for i in 0..self.players.len() {
            let f = self.reward_fns[i];
            if f == RewardFn::None {
                self.rewards[i] = 0.0;
                continue;
            }
            let now = self.reward_params(i);
            let prev = self.reward_prev[i].unwrap_or(now);
            self.rewards[i] = f.reward(&now, &prev);
            self.reward_prev[i] = Some(now);
        }
    }

    fn update_observations(&mut self) {
        let len = self.normalizer.len();
        self.sight.update(&self.players);
        for i in 0..self.players.len() {
            let out = &mut self.obs[i * len..(i + 1) * len];
            raw_observation(i, &self.players, &self.sight, &self.field, &self.score, out);
            self.normalizer.normalize(out);
        }
    }

    /// The normalised observation of a player (length [`CtfConfig::obs_len`]).
    pub fn observation(&self, player: PlayerId) -> &[f32] {
        let len = self.normalizer.len();
        &self.obs[player.0 * len..(player.0 + 1) * len]
    }

    /// The rewards of the last step, by player.
    pub fn rewards(&self) -> &[f64] {
        &self.rewards
    }

    /// The game status after the last step.
    pub fn status(&self) -> Status {
        self.status
    }

    /// PettingZoo `terminated` (broadcast to every agent): a team won.
    pub fn terminated(&self) -> bool {
        matches!(self.status, Status::Won(_))
    }

    /// PettingZoo `truncated` (broadcast to every agent): time ran out.
    pub fn truncated(&self) -> bool {
        self.status == Status::TimeUp
    }

    /// The players' states.
    pub fn players(&self) -> &[Player] {
        &self.players
    }

    /// The flags, blue first.
    pub fn flags(&self) -> &[Flag; 2] {
        &self.flags
    }

    /// The score counters.
    pub fn score(&self) -> &Score {
        &self.score
    }

    /// Simulated seconds since reset.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Env steps since reset.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Whether a player left the field in the last substep of the last step.
    pub fn out_of_bounds(&self, player: PlayerId) -> bool {
        self.agent_oob[player.0]
    }

    /// The configuration.
    pub fn config(&self) -> &CtfConfig {
        &self.cfg
    }

    /// The field geometry.
    pub fn field(&self) -> &Field {
        &self.field
    }

    /// The observation normaliser (to unnormalise observations).
    pub fn normalizer(&self) -> &ObsNormalizer {
        &self.normalizer
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::distance;
    use crate::observation::idx;

    const STOP4: [Action; 4] = [Action::STOP; 4];

    fn env() -> CtfEnv {
        CtfEnv::new(CtfConfig::default()).unwrap()
    }

    fn place(env: &mut CtfEnv, player: usize, pos: [f64; 2], heading: f64) {
        let p = &mut env.players[player];
        p.pos = pos;
        p.prev_pos = pos;
        p.heading = heading;
    }

    #[test]
    fn a_player_near_the_opponent_flag_picks_it_up() {
        let mut e = env();
        e.set_rewards(RewardFn::CustomRew2);
        // The first step's snapshot is compared with itself (no edges), so take one first.
        e.step(&STOP4).unwrap();
        place(&mut e, 0, [30.0, 50.0], -90.0); // blue, 5 m from the red flag
        e.step(&STOP4).unwrap();
        assert!(e.players[0].has_flag && e.flags[1].taken);
        assert_eq!(e.score.blue_grabs, 1);
        assert_eq!(e.rewards()[0], 1.0, "custom_rew2: +1 for the grab");
        assert_eq!(
            e.rewards()[2],
            -1.0,
            "custom_rew2: −1 for the opponents' grab"
        );
        let obs = e.observation(PlayerId(0));
        assert_eq!(obs[idx::HAS_FLAG], 1.0);
    }

    #[test]
    fn defenders_tag_intruders_who_then_drive_home_and_untag() {
        let mut e = env();
        // Blue player 0 deep in red's half, red player 2 (on its own side) right next to it.
        place(&mut e, 0, [60.0, 50.0], -90.0);
        place(&mut e, 2, [55.0, 50.0], 90.0);
        e.step(&STOP4).unwrap();
        assert!(e.players[0].is_tagged);
        assert_eq!(e.score.red_tags, 1);
        assert_eq!(e.players[2].tagging_cooldown, 0.0);
        assert_eq!(e.agent_captures[2], Some(0));
        // The tagged player ignores its actions and heads home at full speed.
        let mut steps = 0;
        while e.players[0].is_tagged {
            e.step(&STOP4).unwrap();
            steps += 1;
            assert!(steps < 200, "never untagged");
        }
        assert!(distance(e.players[0].pos, e.field.flag_home[0]) < 10.0);
        assert_eq!(
            e.players[2].tagging_cooldown,
            (steps as f64 + 1.0).min(30.0)
        );
    }

    #[test]
    fn carrying_the_flag_home_wins_the_game() {
        let mut e = env();
        place(&mut e, 0, [101.5, 50.0], 90.0); // just on red's side, facing home
        e.players[0].has_flag = true;
        e.flags[1].taken = true;
        e.flag_pickup[0] = true;
        let status = e
            .step(&[Action::FULL_AHEAD, Action::STOP, Action::STOP, Action::STOP])
            .unwrap();
        assert_eq!(status, Status::Won(Team::Blue));
        assert!(e.terminated() && !e.truncated());
        assert_eq!(e.score.blue_captures, 1);
        assert!(!e.flags[1].taken && e.flags[1].pos == e.field.flag_home[1]);
        assert_eq!(e.step(&STOP4), Err(StepError::GameOver));
    }

    fn drive_out_of_bounds(oob_counts_as_tag: bool) -> CtfEnv {
        let cfg = CtfConfig {
            oob_counts_as_tag,
            ..CtfConfig::default()
        };
        let mut e = CtfEnv::new(cfg).unwrap();
        place(&mut e, 0, [150.0, 3.0], 180.0); // heading south, 1 m from the margin
        e.players[0].has_flag = true;
        e.flags[1].taken = true;
        for _ in 0..3 {
            e.step(&[Action::FULL_AHEAD, Action::STOP, Action::STOP, Action::STOP])
                .unwrap();
        }
        e
    }

    #[test]
    fn leaving_the_field_costs_the_flag_and_counts_as_a_tag_by_default() {
        let e = drive_out_of_bounds(true);
        assert!(!e.players[0].has_flag && !e.flags[1].taken);
        assert!(e.score.red_tags >= 1, "OOB credits the opponents (A1)");
        assert!(
            e.players[0].pos[1] >= 2.0 - 0.2,
            "bounced back in: {:?}",
            e.players[0].pos
        );
        let e = drive_out_of_bounds(false);
        assert_eq!(e.score.red_tags, 0, "the option turns the credit off");
        assert!(!e.players[0].has_flag);
    }

    #[test]
    fn games_without_a_capture_are_truncated_at_max_time() {
        let mut e = env();
        for _ in 0..420 {
            assert_eq!(e.status(), Status::Running);
            e.step(&STOP4).unwrap();
        }
        assert_eq!(e.status(), Status::TimeUp);
        assert!(e.truncated() && !e.terminated());
        assert_eq!(e.time(), 420.0);
    }

    #[test]
    fn reset_observation_matches_the_geometry() {
        let e = env();
        let o = e.observation(PlayerId(0)); // blue at (150, 33.3), facing west
        let dmax = e.field.max_distance() as f32;
        let dist = |n: f32| (n + 1.0) * dmax / 2.0;
        assert!((dist(o[idx::OPPONENT_HOME_DISTANCE]) - 126.11).abs() < 0.01);
        assert!((dist(o[idx::OWN_HOME_DISTANCE]) - 30.05).abs() < 0.01);
        assert_eq!(o[idx::SPEED], -1.0);
        assert_eq!(o[idx::ON_SIDE], 1.0);
        assert_eq!(o[idx::TAGGING_COOLDOWN], 1.0);
        assert_eq!(
            o[idx::SCRIMMAGE_BEARING],
            0.0,
            "facing west, the line is dead ahead"
        );
        assert!(
            (o[idx::SCRIMMAGE_DISTANCE] - 0.0).abs() < 1e-6,
            "50 m away: 2·50/100 − 1 = 0"
        );
    }

    #[test]
    fn any_team_size_plays() {
        let cfg = CtfConfig {
            team_size: 3,
            ..CtfConfig::default()
        };
        let mut e = CtfEnv::new(cfg.clone()).unwrap();
        assert_eq!(e.observation(PlayerId(5)).len(), 61);
        assert_eq!(cfg.obs_len(), 61);
        assert_eq!(
            e.step(&STOP4),
            Err(StepError::ActionCount {
                expected: 6,
                got: 4
            })
        );
        e.step(&[Action::FULL_AHEAD; 6]).unwrap();
        assert_eq!(e.players[4].start, [50.0, 50.0]);
    }
}
