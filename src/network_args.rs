//! The BERTeam network's options, shared by every command that trains one.

use berteam_selector::BerteamConfig;

/// The library's defaults (one source of truth; clap shows them in `--help`).
fn d() -> BerteamConfig {
    BerteamConfig::new(1)
}

/// BERTeam's architecture (the paper's by default).
#[derive(Debug, Clone, clap::Args)]
pub struct NetworkArgs {
    /// BERTeam's embedding size.
    #[arg(long, default_value_t = d().d_model)]
    d_model: usize,
    /// BERTeam's attention heads.
    #[arg(long, default_value_t = d().n_heads)]
    heads: usize,
    /// BERTeam's encoder layers.
    #[arg(long, default_value_t = d().encoder_layers)]
    encoder_layers: usize,
    /// BERTeam's decoder layers.
    #[arg(long, default_value_t = d().decoder_layers)]
    decoder_layers: usize,
    /// BERTeam's feed-forward size [default: 4 · d_model].
    #[arg(long)]
    d_ff: Option<usize>,
    /// BERTeam's dropout.
    #[arg(long, default_value_t = d().dropout)]
    dropout: f64,
}

impl NetworkArgs {
    /// The network for `num_agents` agents.
    pub fn config(&self, num_agents: usize) -> BerteamConfig {
        BerteamConfig {
            d_model: self.d_model,
            n_heads: self.heads,
            encoder_layers: self.encoder_layers,
            decoder_layers: self.decoder_layers,
            d_ff: self.d_ff.unwrap_or(4 * self.d_model),
            dropout: self.dropout,
            ..BerteamConfig::new(num_agents)
        }
    }
}
