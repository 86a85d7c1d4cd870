//! Who is cloned over whom, and who is mutated (spec §5.5: `conservative_breed`, `mutate`).
//!
//! Pure choices on ratings and ages; the run applies them. Ratings are the scaled captain Elo
//! (`P(a beats b) = σ(R_a − R_b)`), so `softmax(−R)` weights an agent by the inverse of its
//! win probability.

use rand::Rng;
use serde::{Deserialize, Serialize};

/// How agents are bred (spec §5.5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BreedingConfig {
    /// Clones per generation (`conservative_breed(k)`): k weak targets drawn without
    /// replacement ∝ softmax(−Elo), k sources with replacement ∝ softmax(Elo). Default 1.
    pub clone_replacements: usize,
    /// An agent can be replaced (cloned over or mutated) only once its age exceeds this many
    /// generations. Default 1000 (so nothing is replaced before generation 1001).
    pub protect_new: u64,
    /// The top agents by captain Elo that are never replaced. Default 3.
    pub elite_protection: usize,
    /// Probability per eligible agent and generation of being replaced by a fresh agent.
    /// Default 0 (the experiment's; the library's was 0.001).
    pub mutation_prob: f64,
    /// Push the replaced agent's rollout buffer into its clone (the research's
    /// `update_with_old_buffer=True`: off-policy data treated as on-policy, spec §9.17).
    /// Default false.
    pub push_old_rollout: bool,
    /// Generations between cloning rounds: clones are drawn every generation, as the research
    /// draws them, and made only in generations `g` with `g % clone_every == 0` (a clone drawn
    /// in another generation is discarded, as one whose target is protected). Default 1
    /// (every generation, the research's). With `protect_new` 1000 and one clone a
    /// generation, the research clones in waves (every agent becomes eligible at generation
    /// 1,000 and most are replaced within about 100 generations, then none until 2,000);
    /// `clone_every` ≈ population spreads the clones over the thousand generations. The
    /// draws being the same, a run is identical to the research's until its first clone.
    #[serde(
        default = "every_generation",
        skip_serializing_if = "is_every_generation"
    )]
    pub clone_every: u64,
    /// The agents the team selector picks most often (the largest noise-free probability of
    /// being in its team) that are never replaced, besides the captain-Elo elite. BERTeam can
    /// put one "partner" in almost every team; cloning over that slot changes every team at
    /// once while the selector keeps choosing the slot. Default 0 (the research protects only
    /// the elite).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub protect_partners: usize,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

fn every_generation() -> u64 {
    1
}

fn is_every_generation(every: &u64) -> bool {
    *every == 1
}

impl BreedingConfig {
    /// Whether the clones drawn in generation `generation` (0-based) are made.
    pub fn clones_due(&self, generation: usize) -> bool {
        (generation as u64).is_multiple_of(self.clone_every.max(1))
    }

    /// The slots [`clones`] must not target this generation as the team selector's favourite
    /// partners ([`protect_partners`](Self::protect_partners) of them), from the selector's
    /// noise-free distribution over ordered teams of `k` (`probs`, asked for only when
    /// needed). None before any agent is older than `protect_new`: every drawn target is
    /// refused then anyway, and the draws do not depend on the protected slots, so skipping
    /// the distribution changes nothing.
    pub fn protected_partners<E>(
        &self,
        ages: &[u64],
        k: usize,
        probs: impl FnOnce() -> Result<Vec<f64>, E>,
    ) -> Result<Vec<usize>, E> {
        if self.protect_partners == 0 || ages.iter().all(|&a| a <= self.protect_new) {
            return Ok(Vec::new());
        }
        let share = team_shares(&probs()?, ages.len(), k);
        Ok(favourite_partners(&share, self.protect_partners))
    }

    /// Checks the settings for a population of `population` agents, naming the first bad one.
    pub fn validate(&self, population: usize) -> Result<(), String> {
        // More elites than agents only means nothing is cloned (a small population keeps
        // the default of 3); more clones than agents is a slip.
        if self.clone_replacements > population {
            return Err(format!(
                "clone_replacements ({}) cannot exceed the population of {population}",
                self.clone_replacements
            ));
        }
        if self.clone_every == 0 {
            return Err(
                "clone_every must be at least 1 (1: a cloning round every generation)".into(),
            );
        }
        if !(0.0..=1.0).contains(&self.mutation_prob) {
            return Err(format!(
                "mutation_prob must lie in [0, 1], got {}",
                self.mutation_prob
            ));
        }
        Ok(())
    }
}

impl Default for BreedingConfig {
    fn default() -> Self {
        Self {
            clone_replacements: 1,
            protect_new: 1000,
            elite_protection: 3,
            mutation_prob: 0.0,
            push_old_rollout: false,
            clone_every: 1,
            protect_partners: 0,
        }
    }
}

/// One clone: `target`'s slot gets a copy of `source`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Replacement {
    /// The slot overwritten.
    pub target: usize,
    /// The agent copied (may equal the target: the research allows it, and it resets the
    /// agent's age).
    pub source: usize,
}

/// `softmax(sign · r)` over `pool`.
fn softmax(ratings: &[f64], pool: &[usize], sign: f64) -> Vec<f64> {
    let max = pool
        .iter()
        .map(|&i| sign * ratings[i])
        .fold(f64::NEG_INFINITY, f64::max);
    let w: Vec<f64> = pool
        .iter()
        .map(|&i| (sign * ratings[i] - max).exp())
        .collect();
    let total: f64 = w.iter().sum();
    w.iter().map(|v| v / total).collect()
}

fn draw(p: &[f64], rng: &mut impl Rng) -> usize {
    let u: f64 = rng.random();
    let mut acc = 0.0;
    for (i, &pi) in p.iter().enumerate() {
        acc += pi;
        if u < acc {
            return i;
        }
    }
    p.len() - 1
}

/// `count` members of `pool` drawn without replacement, each draw from `probs(those left)`.
fn draw_without_replacement_by(
    probs: &dyn Fn(&[usize]) -> Vec<f64>,
    mut pool: Vec<usize>,
    count: usize,
    rng: &mut impl Rng,
) -> Vec<usize> {
    let mut out = Vec::with_capacity(count);
    for _ in 0..count.min(pool.len()) {
        let i = draw(&probs(&pool), rng);
        out.push(pool.remove(i));
    }
    out
}

/// `count` members of `pool` drawn without replacement, each draw ∝ `softmax(sign · r)` of
/// those left.
fn draw_without_replacement(
    ratings: &[f64],
    pool: Vec<usize>,
    count: usize,
    sign: f64,
    rng: &mut impl Rng,
) -> Vec<usize> {
    draw_without_replacement_by(&|left| softmax(ratings, left, sign), pool, count, rng)
}

/// How breeding weighs agents: the distributions over a set of slots that targets and
/// sources are drawn from.
pub trait Selection {
    /// The probability of each slot of `pool` as a clone target (weak agents likelier).
    fn target_probs(&self, pool: &[usize]) -> Vec<f64>;
    /// The probability of each slot of `pool` as a clone source (strong agents likelier).
    fn source_probs(&self, pool: &[usize]) -> Vec<f64>;
    /// The score the elite is ranked by.
    fn score(&self, slot: usize) -> f64;
}

/// Scaled Elo: targets ∝ `softmax(−R)`, sources ∝ `softmax(R)` (spec §5.5).
pub struct EloSelection<'a>(pub &'a [f64]);

impl Selection for EloSelection<'_> {
    fn target_probs(&self, pool: &[usize]) -> Vec<f64> {
        softmax(self.0, pool, -1.0)
    }
    fn source_probs(&self, pool: &[usize]) -> Vec<f64> {
        softmax(self.0, pool, 1.0)
    }
    fn score(&self, slot: usize) -> f64 {
        self.0[slot]
    }
}

/// A win-rate estimate `f ∈ [0, 1]` (MCAA's fitness, spec §6.1): targets ∝ `1 − f`, sources
/// ∝ `f` (uniform where every weight is 0).
pub struct RateSelection<'a>(pub &'a [f64]);

fn proportional(w: impl Iterator<Item = f64>) -> Vec<f64> {
    let w: Vec<f64> = w.map(|x| x.max(0.0)).collect();
    let total: f64 = w.iter().sum();
    if total > 0.0 {
        w.iter().map(|x| x / total).collect()
    } else {
        vec![1.0 / w.len() as f64; w.len()]
    }
}

impl Selection for RateSelection<'_> {
    fn target_probs(&self, pool: &[usize]) -> Vec<f64> {
        proportional(pool.iter().map(|&i| 1.0 - self.0[i]))
    }
    fn source_probs(&self, pool: &[usize]) -> Vec<f64> {
        proportional(pool.iter().map(|&i| self.0[i]))
    }
    fn score(&self, slot: usize) -> f64 {
        self.0[slot]
    }
}

/// `pool` without its `elite` best members by rating (ties: the lower index ranks higher).
fn without_elite(ratings: &[f64], pool: &[usize], elite: usize) -> Vec<usize> {
    let mut ranked = pool.to_vec();
    ranked.sort_by(|&a, &b| ratings[b].total_cmp(&ratings[a]).then(a.cmp(&b)));
    let elite = &ranked[..elite.min(ranked.len())];
    pool.iter()
        .copied()
        .filter(|i| !elite.contains(i))
        .collect()
}

/// The drawn (target, source) pairs whose target is old enough to be replaced: protection is
/// checked after the draws, as in the original.
fn replacements(
    targets: Vec<usize>,
    sources: Vec<usize>,
    ages: &[u64],
    config: &BreedingConfig,
) -> Vec<Replacement> {
    targets
        .into_iter()
        .zip(sources)
        .filter(|&(target, _)| ages[target] > config.protect_new)
        .map(|(target, source)| Replacement { target, source })
        .collect()
}

/// The clones of one generation among the breedable agents `pool` (spec §5.5 with
/// `force_replacements = False`): targets drawn from the pool minus its elite, sources from
/// the pool's agents of the target's kind (`kinds`, per slot: a PPO agent is never copied over
/// a DQN agent); a drawn target is replaced only if its age exceeds `protect_new` (so the
/// realised rate is below `clone_replacements` while agents are young, as in the original).
/// `protected` slots (e.g. [`favourite_partners`]) are never targets.
pub fn clones<K: PartialEq>(
    ratings: &[f64],
    ages: &[u64],
    pool: &[usize],
    kinds: &[K],
    protected: &[usize],
    config: &BreedingConfig,
    rng: &mut impl Rng,
) -> Vec<Replacement> {
    let mut targets = without_elite(ratings, pool, config.elite_protection);
    targets.retain(|t| !protected.contains(t));
    let probs = |left: &[usize]| softmax(ratings, left, -1.0);
    let targets = draw_without_replacement_by(&probs, targets, config.clone_replacements, rng);
    // Each target's source comes from its own kind (the target itself is always among them).
    let drawn: Vec<usize> = targets
        .iter()
        .map(|&t| {
            let sources: Vec<usize> = pool
                .iter()
                .copied()
                .filter(|&s| kinds[s] == kinds[t])
                .collect();
            sources[draw(&softmax(ratings, &sources, 1.0), rng)]
        })
        .collect();
    replacements(targets, drawn, ages, config)
}

/// Each agent's probability of being in a team under `probs` (a distribution over the ordered
/// teams of `k` of `n` agents, team `t`'s members the base-`n` digits of `t`).
pub fn team_shares(probs: &[f64], n: usize, k: usize) -> Vec<f64> {
    let mut share = vec![0.0; n];
    let mut members = Vec::with_capacity(k);
    for (t, &p) in probs.iter().enumerate() {
        members.clear();
        let mut rest = t;
        for _ in 0..k {
            members.push(rest % n);
            rest /= n;
        }
        members.sort_unstable();
        members.dedup();
        members.iter().for_each(|&m| share[m] += p);
    }
    share
}

/// The `count` agents with the largest [`team_shares`] `share`, largest first (ties by index).
pub fn favourite_partners(share: &[f64], count: usize) -> Vec<usize> {
    let mut ranked: Vec<usize> = (0..share.len()).collect();
    ranked.sort_by(|&a, &b| share[b].total_cmp(&share[a]).then(a.cmp(&b)));
    ranked.truncate(count);
    ranked
}

/// [`clones`] with targets drawn from `targets` (already without the elite and whatever else
/// is protected) by `selection`'s target weights, sources from `sources` by its source
/// weights.
pub fn clones_among(
    selection: &dyn Selection,
    targets: Vec<usize>,
    ages: &[u64],
    sources: &[usize],
    config: &BreedingConfig,
    rng: &mut impl Rng,
) -> Vec<Replacement> {
    let probs = |left: &[usize]| selection.target_probs(left);
    let targets = draw_without_replacement_by(&probs, targets, config.clone_replacements, rng);
    if targets.is_empty() || sources.is_empty() {
        return Vec::new();
    }
    let source_p = selection.source_probs(sources);
    let drawn: Vec<usize> = targets
        .iter()
        .map(|_| sources[draw(&source_p, rng)])
        .collect();
    replacements(targets, drawn, ages, config)
}

/// `pool` without its `elite` best members by `selection`'s score.
pub fn without_elite_by(selection: &dyn Selection, pool: &[usize], elite: usize) -> Vec<usize> {
    let scores: Vec<f64> = (0..=pool.iter().copied().max().unwrap_or(0))
        .map(|i| selection.score(i))
        .collect();
    without_elite(&scores, pool, elite)
}

/// The agents replaced by fresh ones this generation (`mutate`): of the pool's agents whose
/// mutation age exceeds `protect_new` and who are not in the global elite (over
/// `ratings`, every agent), `Binomial(eligible, p)` drawn without replacement ∝ softmax(−Elo).
pub fn mutants(
    ratings: &[f64],
    mutation_ages: &[u64],
    pool: &[usize],
    config: &BreedingConfig,
    rng: &mut impl Rng,
) -> Vec<usize> {
    if config.mutation_prob <= 0.0 {
        return Vec::new();
    }
    let everyone: Vec<usize> = (0..ratings.len()).collect();
    let not_elite = without_elite(ratings, &everyone, config.elite_protection);
    let eligible: Vec<usize> = pool
        .iter()
        .copied()
        .filter(|&i| mutation_ages[i] > config.protect_new && not_elite.contains(&i))
        .collect();
    let count = eligible
        .iter()
        .filter(|_| rng.random::<f64>() < config.mutation_prob)
        .count();
    draw_without_replacement(ratings, eligible, count, -1.0, rng)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn config(k: usize, protect: u64, elite: usize) -> BreedingConfig {
        BreedingConfig {
            clone_replacements: k,
            protect_new: protect,
            elite_protection: elite,
            ..BreedingConfig::default()
        }
    }

    /// [`clones`] over every agent of `ratings`, all of one kind.
    fn clones_of_one_kind(
        ratings: &[f64],
        ages: &[u64],
        protected: &[usize],
        config: &BreedingConfig,
        rng: &mut ChaCha8Rng,
    ) -> Vec<Replacement> {
        let pool: Vec<usize> = (0..ratings.len()).collect();
        let kinds = vec![0; ratings.len()];
        clones(ratings, ages, &pool, &kinds, protected, config, rng)
    }

    #[test]
    fn weak_agents_are_replaced_by_strong_ones_and_the_elite_never() {
        let ratings = [2.0, 1.0, 0.0, -1.0, -2.0];
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let (mut target_counts, mut source_counts) = ([0usize; 5], [0usize; 5]);
        for _ in 0..4000 {
            for r in clones_of_one_kind(&ratings, &[10; 5], &[], &config(1, 0, 1), &mut rng) {
                target_counts[r.target] += 1;
                source_counts[r.source] += 1;
            }
        }
        assert_eq!(target_counts[0], 0, "the elite agent is never a target");
        assert_eq!(target_counts.iter().sum::<usize>(), 4000);
        // Targets ∝ e^{−r} among agents 1–4: agent 4 is e³ ≈ 20 times as likely as agent 1.
        let ratio = target_counts[4] as f64 / target_counts[1] as f64;
        assert!((12.0..32.0).contains(&ratio), "{target_counts:?}");
        // Sources ∝ e^{r} over everyone: agent 0 about e ≈ 2.7 times agent 1.
        let ratio = source_counts[0] as f64 / source_counts[1] as f64;
        assert!((2.2..3.3).contains(&ratio), "{source_counts:?}");
    }

    #[test]
    fn a_source_is_always_of_its_targets_kind() {
        // Agent 0 (kind 0) is by far the strongest, yet never copied over a kind-1 agent.
        let ratings = [5.0, 0.0, 0.0, -1.0, -1.0];
        let kinds = [0, 0, 1, 1, 1];
        let pool: Vec<usize> = (0..5).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut by_kind = [0usize; 2];
        for _ in 0..2000 {
            for r in clones(
                &ratings,
                &[10; 5],
                &pool,
                &kinds,
                &[],
                &config(2, 0, 0),
                &mut rng,
            ) {
                assert_eq!(kinds[r.source], kinds[r.target], "{r:?}");
                by_kind[kinds[r.target] as usize] += 1;
            }
        }
        assert!(by_kind[0] > 0 && by_kind[1] > 0, "{by_kind:?}");
    }

    #[test]
    fn cloning_rounds_are_due_every_clone_every_generations() {
        let mut c = BreedingConfig::default();
        assert!(
            (0..5).all(|g| c.clones_due(g)),
            "the research: every generation"
        );
        c.clone_every = 20;
        let due: Vec<usize> = (0..61).filter(|&g| c.clones_due(g)).collect();
        assert_eq!(due, [0, 20, 40, 60]);
        assert!(c.validate(50).is_ok());
        c.clone_every = 0;
        assert!(c.validate(50).unwrap_err().contains("clone_every"));
        c.clone_every = 1;
        assert!(
            c.validate(2).is_ok(),
            "a population of 2 keeps the default elite of 3"
        );
        c.clone_replacements = 3;
        assert!(c
            .validate(2)
            .unwrap_err()
            .contains("clone_replacements (3)"));
        // The research's setting is not written, so earlier configs and digests stay.
        let json = serde_json::to_string(&BreedingConfig::default()).unwrap();
        assert!(!json.contains("clone_every"), "{json}");
    }

    #[test]
    fn favourite_partners_rank_agents_by_their_share_of_teams() {
        // Three agents, ordered teams of 2 (index 3·a + b): team (2, 2) 0.5, (0, 2) 0.3,
        // (1, 0) 0.2, so agent 2 is in 0.8 of teams, agent 0 in 0.5, agent 1 in 0.2.
        let mut probs = vec![0.0; 9];
        probs[8] = 0.5;
        probs[2] = 0.3;
        probs[3] = 0.2;
        let share = team_shares(&probs, 3, 2);
        assert_eq!(favourite_partners(&share, 2), [2, 0]);
        assert_eq!(favourite_partners(&share, 5), [2, 0, 1]);
        assert!(share
            .iter()
            .zip([0.5, 0.2, 0.8])
            .all(|(a, b)| (a - b).abs() < 1e-12));
        // A protected slot is never a target, even as the weakest.
        let ratings = [0.0, 0.0, 0.0, -9.0];
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..200 {
            for r in clones_of_one_kind(&ratings, &[9; 4], &[3], &config(2, 5, 0), &mut rng) {
                assert_ne!(r.target, 3);
            }
        }
    }

    #[test]
    fn protected_targets_mean_no_replacement() {
        let ratings = [0.0; 4];
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let c = config(2, 5, 0);
        let young = clones_of_one_kind(&ratings, &[5; 4], &[], &c, &mut rng);
        assert!(young.is_empty(), "age must exceed protect_new");
        let old = clones_of_one_kind(&ratings, &[6; 4], &[], &c, &mut rng);
        assert_eq!(old.len(), 2);
        assert_ne!(
            old[0].target, old[1].target,
            "targets are drawn without replacement"
        );
        // Some agents old enough, some not: only old targets are replaced.
        for _ in 0..200 {
            for r in clones_of_one_kind(&ratings, &[9, 0, 9, 0], &[], &c, &mut rng) {
                assert!(r.target == 0 || r.target == 2);
            }
        }
    }

    #[test]
    fn mutation_respects_its_probability_age_and_global_elite() {
        let ratings = [3.0, 0.0, 0.0, 0.0, -1.0];
        let pool = [1, 2, 3, 4];
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut c = config(1, 0, 2);
        assert!(mutants(&ratings, &[9; 5], &pool, &c, &mut rng).is_empty());
        c.mutation_prob = 1.0;
        let m = mutants(&ratings, &[9, 9, 9, 9, 0], &pool, &c, &mut rng);
        // Global elite: agents 0 and 1 (ties broken by index); agent 4 too young.
        let mut m = m;
        m.sort();
        assert_eq!(m, vec![2, 3]);
    }
}
