//! Parsing teams and pools of fixed agents from the command line, and loading configs.

use std::path::Path;

use anyhow::{bail, Context, Result};
use mctf::{CtfConfig, FixedAgent};

/// Parses a comma-separated list of agent indices, e.g. `2,5`.
pub fn parse_agents(list: &str, what: &str) -> Result<Vec<FixedAgent>> {
    let agents: Vec<FixedAgent> = list
        .split(',')
        .map(|s| s.parse::<FixedAgent>())
        .collect::<Result<_, _>>()
        .map_err(|e| anyhow::anyhow!("{what}: {e}"))?;
    if agents.is_empty() {
        bail!("{what}: no agents given");
    }
    Ok(agents)
}

/// Parses a team and checks it has `team_size` members.
pub fn parse_team(list: &str, what: &str, team_size: usize) -> Result<Vec<FixedAgent>> {
    let team = parse_agents(list, what)?;
    if team.len() != team_size {
        bail!(
            "{what}: a team has {team_size} members, got {} ({list})",
            team.len()
        );
    }
    Ok(team)
}

/// Parses layer widths such as `64,64` (the `--hidden` option).
pub fn parse_widths(list: &str, what: &str) -> Result<Vec<usize>> {
    list.split(',')
        .map(|s| s.trim().parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|_| anyhow::anyhow!("{what}: a list of widths such as 64,64, got {list}"))
}

/// The default research config, or the one in `path` (validated).
pub fn load_config(path: Option<&Path>) -> Result<CtfConfig> {
    match path {
        None => Ok(CtfConfig::default()),
        Some(p) => {
            let text = berteam_io::read_text(p)
                .with_context(|| format!("cannot read config {}", p.display()))?;
            CtfConfig::from_json(&text).with_context(|| format!("in {}", p.display()))
        }
    }
}

/// "2: att hard, 5: def hard".
pub fn describe(team: &[FixedAgent]) -> String {
    team.iter()
        .map(|a| a.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}
