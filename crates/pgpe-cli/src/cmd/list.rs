//! `pgpe list`: every environment, controller and strategy with its defaults, as TOML.

use anyhow::Result;
use pgpe::policy::{Activation, PolicySpec};
use pgpe::strategy::{Preset, StrategyConfig};

fn table<T: serde::Serialize>(value: &T) -> Result<toml::Table> {
    Ok(toml::Table::try_from(value)?)
}

/// Prints `[env.KIND]`, `[policy.KIND]` and `[strategy.KIND]` tables of defaults.
pub fn run() -> Result<()> {
    let mut root = toml::Table::new();
    let mut envs = toml::Table::new();
    for env in pgpe_envs::all_defaults() {
        let mut t = table(&env)?;
        let kind = t.remove("kind").and_then(|k| k.as_str().map(String::from));
        envs.insert(kind.unwrap_or_default(), t.into());
    }
    let mut policies = toml::Table::new();
    let jordan = PolicySpec::Jordan {
        hidden: 10,
        output: Activation::Tanh,
        feedback: true,
    };
    for spec in [PolicySpec::default(), jordan] {
        let mut t = table(&spec)?;
        let kind = t.remove("kind").and_then(|k| k.as_str().map(String::from));
        policies.insert(kind.unwrap_or_default(), t.into());
    }
    let mut strategies = toml::Table::new();
    for s in StrategyConfig::all_defaults() {
        let mut t = table(&s)?;
        t.remove("kind");
        strategies.insert(s.kind().to_string(), t.into());
    }
    let mut presets = toml::Table::new();
    for preset in Preset::ALL {
        presets.insert(preset.name().into(), table(&preset.config())?.into());
    }
    let mut by_kind = toml::Table::new();
    by_kind.insert("pgpe".into(), presets.into());
    root.insert("env".into(), envs.into());
    root.insert("policy".into(), policies.into());
    root.insert("strategy".into(), strategies.into());
    root.insert("preset".into(), by_kind.into());
    outln!(
        "# Defaults. Use as `env = {{ kind = \"cartpole\", ... }}`, `policy = {{ kind = \"linear\", ... }}`,"
    );
    outln!(
        "# `strategy = {{ kind = \"pgpe\", ... }}` in experiment files, or with `pgpe train --set KEY=VALUE`."
    );
    outln!(
        "# `[preset.pgpe.NAME]`: the values of each preset (`strategy = {{ kind = \"pgpe\", preset = \"clipup\", ... }}`)."
    );
    out!("{}", toml::to_string(&root)?);
    Ok(())
}
