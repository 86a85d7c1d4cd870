//! Fuzzed saved files: DQN and PPO agents, BERTeam and MCAA selectors, and comparison-run
//! checkpoints, truncated or with bytes changed — also with the frame's checksum recomputed, so
//! that the damage reaches the parsers behind it. Every load returns a value or an error; none
//! panics.
//!
//! CI runs 256 cases per file kind from a fixed seed; `BERTEAM_FUZZ_CASES=10000` runs more.

use berteam_dqn::{DqnAgent, DqnConfig};
use berteam_experiments::comparison::{
    AgentKind, Algorithm, ComparisonConfig, ComparisonRun, IslandConfig,
};
use berteam_io::fnv1a;
use berteam_ppo::{PpoAgent, PpoConfig};
use berteam_selector::{BerteamConfig, McaaSelector};
use proptest::prelude::*;

mod common;
use common::{cases, runner};

/// A damage: cut at a fraction of the length, or set a byte at a fraction to a value; and
/// whether the trailing checksum is recomputed afterwards.
#[derive(Debug, Clone)]
enum Damage {
    Truncate(f64),
    Set(f64, u8),
}

fn damage() -> impl Strategy<Value = (Vec<Damage>, bool)> {
    let one = prop_oneof![
        (0.0f64..1.0).prop_map(Damage::Truncate),
        ((0.0f64..1.0), any::<u8>()).prop_map(|(at, b)| Damage::Set(at, b)),
    ];
    (prop::collection::vec(one, 1..4), any::<bool>())
}

fn apply(bytes: &[u8], damages: &[Damage], reframe: bool) -> Vec<u8> {
    let mut out = bytes.to_vec();
    for d in damages {
        match *d {
            Damage::Truncate(at) => out.truncate((at * out.len() as f64) as usize),
            Damage::Set(at, b) if !out.is_empty() => {
                let i = ((at * out.len() as f64) as usize).min(out.len() - 1);
                out[i] = b;
            }
            Damage::Set(..) => {}
        }
    }
    if reframe && out.len() >= 8 {
        let n = out.len() - 8;
        let sum = fnv1a(&out[..n]);
        out[n..].copy_from_slice(&sum.to_le_bytes());
    }
    out
}

fn fuzz(name: &str, bytes: &[u8], load: &dyn Fn(&[u8]) -> bool) {
    let mut runner = runner(3);
    let refused = std::cell::Cell::new(0u32);
    runner
        .run(&damage(), |(damages, reframe)| {
            let damaged = apply(bytes, &damages, reframe);
            if !load(&damaged) {
                refused.set(refused.get() + 1);
            }
            Ok(())
        })
        .unwrap();
    assert!(load(bytes), "{name}: the undamaged file loads");
    eprintln!("{name}: {} cases, {} refused", cases(), refused.get());
    assert!(refused.get() > 0, "{name}: some damage is noticed");
}

#[test]
fn damaged_agent_files_are_refused_or_loaded() {
    let dqn = DqnAgent::new(
        DqnConfig {
            hidden: vec![8],
            buffer_size: 50,
            ..DqnConfig::mctf()
        },
        1,
    )
    .unwrap();
    fuzz("dqn agent", &dqn.to_bytes(), &|b| {
        let Ok(mut a) = DqnAgent::from_bytes(b) else {
            return false;
        };
        // What loads must also work: decisions and learning from a game.
        let d = a.config().obs_len;
        let rec = berteam_dqn::DqnRecord {
            obs: vec![0.1; 3 * d],
            actions: vec![0, 1, 0],
            rewards: vec![0.0, 1.0, -1.0],
            final_obs: vec![0.0; d],
            terminated: true,
        };
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
        let _ = a.actor_any(false).choose(&vec![0.0; d], &mut rng);
        let _ = a.absorb(&rec);
        true
    });
    let mut ppo_config = PpoConfig::mctf();
    ppo_config.net.policy_hidden = vec![8];
    ppo_config.net.value_hidden = vec![8];
    let ppo = PpoAgent::new(ppo_config, 2).unwrap();
    fuzz("ppo agent", &ppo.to_bytes(), &|b| {
        let Ok(a) = PpoAgent::from_bytes(b) else {
            return false;
        };
        let d = a.config().net.obs_len;
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
        let mut scratch = berteam_ppo::Scratch::default();
        let _ = a
            .net()
            .act_one(&vec![0.0; d], false, &mut rng, &mut scratch);
        true
    });
}

#[test]
fn damaged_selector_and_run_checkpoints_are_refused_or_loaded() {
    let mut config = ComparisonConfig::new(Algorithm::TABLE2[0]);
    config.islands = vec![
        IslandConfig {
            kind: AgentKind::Ppo,
            hidden: vec![4],
            agents: 2,
        },
        IslandConfig {
            kind: AgentKind::Dqn,
            hidden: vec![4],
            agents: 2,
        },
    ];
    config.dqn.buffer_size = 20;
    config.model = BerteamConfig {
        d_model: 8,
        n_heads: 2,
        encoder_layers: 1,
        decoder_layers: 1,
        d_ff: 16,
        ..BerteamConfig::new(4)
    };
    let run = ComparisonRun::new(config.clone()).unwrap();
    let bytes = run.to_bytes().unwrap();
    fuzz("comparison checkpoint", &bytes, &|b| {
        ComparisonRun::from_bytes(b, &config).is_ok()
    });
    let selector = match run.selector() {
        berteam_experiments::comparison::Selector::Berteam(b) => b.to_bytes(None).unwrap(),
        _ => unreachable!("a BERTeam run"),
    };
    let device = burn::prelude::Device::flex();
    fuzz("berteam selector", &selector, &|b| {
        let Ok((mut sel, _)) =
            berteam_selector::BerteamSelector::from_bytes(b, &device, Some(&config.model))
        else {
            return false;
        };
        // What loads must also work: a distribution, samples, a recorded win and an update.
        let mut rng = <berteam_selector::SelectorRng as rand::SeedableRng>::seed_from_u64(0);
        let _ = sel.exact_distribution(2, None, None);
        let _ = berteam_selector::TeamSelector::sample(&mut sel, 2, 2, None, None, &mut rng);
        let _ = sel.record(vec![0, 1], 1.0, 1.0);
        let _ = sel.update(4, 2, &mut rng);
        true
    });
    let mcaa = McaaSelector::new(vec![0, 0, 1], 0.1).unwrap();
    let json = serde_json::to_vec(&mcaa).unwrap();
    fuzz("mcaa mainland", &json, &|b| {
        serde_json::from_slice::<McaaSelector>(b).is_ok_and(|m| m.check().is_ok())
    });
}
