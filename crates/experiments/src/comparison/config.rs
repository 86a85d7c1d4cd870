//! The settings of a Table 2 run, every default the research's comparison setup (spec §6.3).

use berteam_dqn::DqnConfig;
use berteam_ppo::PpoConfig;
use berteam_selector::BerteamConfig;
use mctf::CtfConfig;
use serde::{Deserialize, Serialize};

use super::ComparisonError;
use crate::population::{BreedingConfig, TeamTrainingConfig, MAX_POPULATION};

/// What kind of learner an island holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum AgentKind {
    /// stable-baselines3's PPO.
    Ppo,
    /// stable-baselines3's DQN.
    Dqn,
}

/// One island: a population of one agent kind and network size, cloned only within itself.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IslandConfig {
    /// The agents' kind.
    pub kind: AgentKind,
    /// Hidden widths (PPO: both networks; DQN: the Q-network).
    pub hidden: Vec<usize>,
    /// Agents on the island.
    pub agents: usize,
}

impl IslandConfig {
    /// A name such as `PPO[64,64]`.
    pub fn label(&self) -> String {
        let kind = match self.kind {
            AgentKind::Ppo => "PPO",
            AgentKind::Dqn => "DQN",
        };
        let widths: Vec<String> = self.hidden.iter().map(usize::to_string).collect();
        format!("{kind}[{}]", widths.join(","))
    }
}

/// The research's four islands of 15: PPO `[64,64]`, PPO `[96,96]`, DQN `[64,64]`, DQN `[96,96]`.
pub fn research_islands() -> Vec<IslandConfig> {
    let island = |kind, w: usize| IslandConfig {
        kind,
        hidden: vec![w, w],
        agents: 15,
    };
    vec![
        island(AgentKind::Ppo, 64),
        island(AgentKind::Ppo, 96),
        island(AgentKind::Dqn, 64),
        island(AgentKind::Dqn, 96),
    ]
}

/// Who builds the teams.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum SelectorKind {
    /// BERTeam, teams built around uniformly random captains.
    Berteam,
    /// MCAA's mainland, no captains.
    Mcaa,
}

/// Who is cloned over whom.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum BreederKind {
    /// Coevolution's rule: weak agents by fitness replaced by clones of strong ones (§5.5).
    Fitness,
    /// The research's "MAP-Elites": the niche-protected rule of §6.2 (unique behaviours
    /// protected, targets by fitness relative to their niche).
    NicheProtected,
    /// A real MAP-Elites archive: a grid over the behaviour descriptor whose cell elites are
    /// protected and are the only clone sources.
    GridArchive,
}

/// One of the compared algorithms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Algorithm {
    /// The team selector.
    pub selector: SelectorKind,
    /// The breeder.
    pub breeder: BreederKind,
}

impl Algorithm {
    /// The research's four hybrids, in Table 2's order.
    pub const TABLE2: [Algorithm; 4] = [
        Algorithm {
            selector: SelectorKind::Berteam,
            breeder: BreederKind::Fitness,
        },
        Algorithm {
            selector: SelectorKind::Mcaa,
            breeder: BreederKind::Fitness,
        },
        Algorithm {
            selector: SelectorKind::Berteam,
            breeder: BreederKind::NicheProtected,
        },
        Algorithm {
            selector: SelectorKind::Mcaa,
            breeder: BreederKind::NicheProtected,
        },
    ];

    /// The (readable, slug) words of the selector and of the breeder.
    fn words(&self) -> [(&'static str, &'static str); 2] {
        let selector = match self.selector {
            SelectorKind::Berteam => ("BERTeam", "berteam"),
            SelectorKind::Mcaa => ("MCAA", "mcaa"),
        };
        let breeder = match self.breeder {
            BreederKind::Fitness => ("coevolution", "coevolution"),
            BreederKind::NicheProtected => ("MAP-Elites", "map-elites"),
            BreederKind::GridArchive => ("MAP-Elites grid", "map-elites-grid"),
        };
        [selector, breeder]
    }

    /// A readable name, e.g. `BERTeam + coevolution`.
    pub fn name(&self) -> String {
        let [(s, _), (b, _)] = self.words();
        format!("{s} + {b}")
    }

    /// A name for folders and the command line, e.g. `berteam-coevolution`.
    pub fn slug(&self) -> String {
        let [(_, s), (_, b)] = self.words();
        format!("{s}-{b}")
    }

    /// Parses a [`slug`](Self::slug).
    pub fn from_slug(s: &str) -> Option<Algorithm> {
        let all = [
            BreederKind::Fitness,
            BreederKind::NicheProtected,
            BreederKind::GridArchive,
        ];
        [SelectorKind::Berteam, SelectorKind::Mcaa]
            .into_iter()
            .flat_map(|selector| all.map(|breeder| Algorithm { selector, breeder }))
            .find(|a| a.slug() == s)
    }

    /// The paper's Table 2 figures for this algorithm, if it is one of the four: `A[Elo]`,
    /// seconds per generation, seconds per team-selector update.
    pub fn paper(&self) -> Option<(f64, f64, f64)> {
        let i = Self::TABLE2.iter().position(|a| a == self)?;
        Some(
            [
                (919.0, 13.0, 46.0),
                (817.0, 13.0, 0.0),
                (883.0, 36.0, 45.0),
                (809.0, 35.0, 0.0),
            ][i],
        )
    }
}

/// The behaviour descriptor and niches of the MAP-Elites breeders (spec §6.2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NicheConfig {
    /// Niche radius in behaviour space. The research: 1.0.
    pub radius: f64,
    /// Games per opponent team when measuring an agent's aggression. The research: 1.
    pub trials: usize,
    /// Grid archive: the cell width in `log2(aggression)` (a ratio metric, so cells are
    /// multiplicative). Default 0.5 (cells of ×1.41).
    pub cell_width: f64,
}

impl Default for NicheConfig {
    fn default() -> Self {
        Self {
            radius: 1.0,
            trials: 1,
            cell_width: 0.5,
        }
    }
}

/// Every setting of one algorithm's run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComparisonConfig {
    /// The algorithm.
    pub algorithm: Algorithm,
    /// Generations. Default 4000 (the research's).
    pub generations: usize,
    /// Seed: every random draw comes from generators derived from it.
    pub seed: u64,
    /// Games per generation. Default 16.
    pub games_per_generation: usize,
    /// The islands. Default [`research_islands`].
    pub islands: Vec<IslandConfig>,
    /// PPO settings (hidden sizes come from the island). Default SB3's for the game.
    pub ppo: PpoConfig,
    /// DQN settings (hidden sizes from the island). Default SB3's with replay 10000.
    pub dqn: DqnConfig,
    /// The game. Default the research configuration (keepout 5, no untag patch).
    pub game: CtfConfig,
    /// Breeding: one clone per generation, protect 500, elite 1, no mutation.
    pub breeding: BreedingConfig,
    /// BERTeam's schedule and buffer: the library defaults (update every 10 generations,
    /// 512 samples in minibatches of 64, no IPW, no age decay, noise half-life 400).
    pub team_training: TeamTrainingConfig,
    /// BERTeam's network. Default the paper's.
    pub model: BerteamConfig,
    /// MCAA's logit step η. Default 32·ln10/400.
    pub mcaa_update_rate: f64,
    /// MCAA's fitness EMA rate. Default 0.01.
    pub fitness_rate: f64,
    /// MCAA's initial fitness. Default 0.5.
    pub fitness_start: f64,
    /// Classic Elo step of the captains (fitness of the BERTeam runs). Default 32.
    pub k_captain: f64,
    /// MAP-Elites' descriptor and niches.
    pub niches: NicheConfig,
}

impl ComparisonConfig {
    /// The research's setup for `algorithm`.
    pub fn new(algorithm: Algorithm) -> Self {
        let game = CtfConfig::default();
        Self {
            algorithm,
            generations: 4000,
            seed: 0,
            games_per_generation: 16,
            islands: research_islands(),
            ppo: PpoConfig::new(game.obs_len(), mctf::NUM_ACTIONS),
            dqn: DqnConfig::new(game.obs_len(), mctf::NUM_ACTIONS),
            breeding: BreedingConfig {
                clone_replacements: 1,
                protect_new: 500,
                elite_protection: 1,
                mutation_prob: 0.0,
                push_old_rollout: false,
                clone_every: 1,
                protect_partners: 0,
            },
            team_training: TeamTrainingConfig {
                train_freq: 10,
                ..TeamTrainingConfig::default()
            },
            model: BerteamConfig::new(research_islands().iter().map(|i| i.agents).sum()),
            mcaa_update_rate: berteam_selector::mcaa::default_update_rate(),
            fitness_rate: 0.01,
            fitness_start: 0.5,
            k_captain: 32.0,
            niches: NicheConfig::default(),
            game,
        }
    }

    /// Agents in all islands.
    pub fn population(&self) -> usize {
        self.islands.iter().map(|i| i.agents).sum()
    }

    /// The island of each slot.
    pub fn island_of(&self) -> Vec<usize> {
        self.islands
            .iter()
            .enumerate()
            .flat_map(|(i, isl)| std::iter::repeat_n(i, isl.agents))
            .collect()
    }

    /// The PPO settings of island `i`.
    pub fn ppo_for(&self, island: &IslandConfig) -> PpoConfig {
        let mut c = self.ppo.clone();
        c.net.policy_hidden = island.hidden.clone();
        c.net.value_hidden = island.hidden.clone();
        c
    }

    /// The DQN settings of island `i`.
    pub fn dqn_for(&self, island: &IslandConfig) -> DqnConfig {
        DqnConfig {
            hidden: island.hidden.clone(),
            ..self.dqn.clone()
        }
    }

    /// Checks the settings, naming the first bad one.
    pub fn validate(&self) -> Result<(), ComparisonError> {
        let bad = |m: String| Err(ComparisonError::Config(m));
        self.game
            .validate()
            .map_err(|e| ComparisonError::Config(e.to_string()))?;
        if self.islands.is_empty() || self.islands.iter().any(|i| i.agents == 0) {
            return bad("every island needs at least one agent".into());
        }
        let n = self.population();
        if n > MAX_POPULATION {
            return bad(format!(
                "{n} agents; the population is limited to {}",
                MAX_POPULATION
            ));
        }
        if self.algorithm.selector == SelectorKind::Berteam && n < 2 {
            return bad(format!(
                "BERTeam's runs need at least two agents (their captains are drawn at random \
                 from the others), the islands hold {n}"
            ));
        }
        if self.model.num_agents != n {
            return bad(format!(
                "BERTeam's vocabulary has {} agents, the islands {n}",
                self.model.num_agents
            ));
        }
        if self.games_per_generation == 0 || self.games_per_generation > 100_000 {
            return bad("games per generation must be in 1..=100000".into());
        }
        if self.generations == 0 || self.generations > 10_000_000 {
            return bad("generations must be in 1..=10,000,000".into());
        }
        if !(self.mcaa_update_rate.is_finite() && self.mcaa_update_rate >= 0.0) {
            return bad(format!(
                "the MCAA update rate {} must be finite and non-negative",
                self.mcaa_update_rate
            ));
        }
        self.validate_breeding()
    }

    /// Breeding, team training, the fitness and the niches, then every island's learners
    /// ([`Self::validate`]'s part).
    fn validate_breeding(&self) -> Result<(), ComparisonError> {
        let bad = |m: String| Err(ComparisonError::Config(m));
        self.breeding
            .validate(self.population())
            .map_err(ComparisonError::Config)?;
        self.team_training
            .validate()
            .map_err(ComparisonError::Config)?;
        crate::population::check_elo_steps(&[self.k_captain]).map_err(ComparisonError::Config)?;
        // The research's comparison runs mutate nothing and push no old rollouts; this run does
        // not implement either, so it refuses them rather than ignore them.
        if self.breeding.mutation_prob != 0.0 || self.breeding.push_old_rollout {
            return bad(
                "mutation and push_old_rollout are not implemented in the comparison (the research runs it without)"
                    .into(),
            );
        }
        if self.team_training.ipw_cap.is_some() {
            return bad(
                "inverse-probability weights are not implemented in the comparison (the research runs it without)"
                    .into(),
            );
        }
        let unit = |v: f64| (0.0..=1.0).contains(&v);
        if !unit(self.fitness_rate) || !unit(self.fitness_start) {
            return bad("the fitness rate and start lie in [0, 1]".into());
        }
        let n = &self.niches;
        let finite = n.radius.is_finite() && n.cell_width.is_finite();
        if !(finite && n.radius >= 0.0 && n.cell_width > 0.0) || n.trials == 0 || n.trials > 1000 {
            return bad(
                "niche radius must be finite and ≥ 0, cell width positive, trials in 1..=1000"
                    .into(),
            );
        }
        for island in &self.islands {
            match island.kind {
                AgentKind::Ppo => self.ppo_for(island).validate(),
                AgentKind::Dqn => self.dqn_for(island).validate(),
            }
            .map_err(|e| ComparisonError::Config(format!("{}: {e}", island.label())))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_research_setup_is_the_default() {
        let c = ComparisonConfig::new(Algorithm::TABLE2[0]);
        assert_eq!(c.population(), 60);
        assert_eq!(c.island_of()[14..16], [0, 1]);
        assert_eq!(c.islands[3].label(), "DQN[96,96]");
        assert!(c.validate().is_ok());
        let mut m = c.clone();
        m.breeding.mutation_prob = 0.1;
        assert!(m
            .validate()
            .unwrap_err()
            .to_string()
            .contains("not implemented"));
        for a in Algorithm::TABLE2 {
            assert_eq!(Algorithm::from_slug(&a.slug()), Some(a));
        }
        assert_eq!(Algorithm::TABLE2[3].name(), "MCAA + MAP-Elites");
    }

    #[test]
    fn bad_selector_elo_and_breeding_settings_are_refused_by_name() {
        let c = ComparisonConfig::new(Algorithm::TABLE2[0]);
        let err = |edit: &dyn Fn(&mut ComparisonConfig)| {
            let mut bad = c.clone();
            edit(&mut bad);
            bad.validate().unwrap_err().to_string()
        };
        assert!(err(&|b| b.k_captain = f64::NAN).contains("Elo steps"));
        assert!(err(&|b| b.k_captain = -5.0).contains("Elo steps"));
        assert!(err(&|b| b.team_training.learning_rate = f64::INFINITY).contains("learning rate"));
        assert!(err(&|b| b.team_training.minibatch = 0).contains("minibatch"));
        assert!(err(&|b| b.breeding.clone_replacements = 100).contains("population of 60"));
    }
}
