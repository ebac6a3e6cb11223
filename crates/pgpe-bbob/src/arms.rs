//! # The arms of a bbob run: named strategies, built in or from a TOML file
//!
//! Built in (`--strategy pgpe,clipup,snes`): `pgpe` (the paper's PGPE, symmetric
//! sampling), `clipup` (the `clipup` preset), `clipup-sigma` (the same with
//! `step_scale = "sigma"`: ClipUp's α and v_max in units of mean(σ)/σ_init), `supersym` (the paper's PGPE with
//! super-symmetric sampling, 4 samples per generation), `snes` (separable NES at its
//! published defaults), `cmaes` (CMA-ES at the tutorial's defaults, σ₀ = 1), `es` (ES Original), `es-derandom` (ES Derandom), `spsa` (SPSA
//! Original). Each at the library's defaults: nothing is tuned for bbob.
//!
//! A file (`--arms FILE`) lists arms as an experiment file does:
//!
//! ```toml
//! [[arms]]
//! name = "snes-small"
//! strategy = { kind = "snes", sigma_init = 0.5 }
//! ```

use serde::{Deserialize, Serialize};

use pgpe::strategy::{
    CmaEsConfig, EsConfig, PgpeConfig, PgpeSampling, Preset, SnesConfig, SpsaConfig, StepScale,
    StrategyConfig,
};
use pgpe::{Error, Result};

use crate::optimise::check_strategy;

/// One arm: a name (letters, digits, `-`, `_`; COCO's algorithm name and a folder name)
/// and its strategy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BbobArm {
    /// The name.
    pub name: String,
    /// The strategy.
    pub strategy: StrategyConfig,
}

/// The built-in arm names.
pub const BUILT_IN: [&str; 9] = [
    "pgpe",
    "clipup",
    "clipup-sigma",
    "supersym",
    "snes",
    "cmaes",
    "es",
    "es-derandom",
    "spsa",
];

/// The built-in arm `name`, if there is one.
pub fn built_in(name: &str) -> Option<BbobArm> {
    let strategy = match name {
        "pgpe" => StrategyConfig::Pgpe(PgpeConfig::default()),
        "clipup" => StrategyConfig::Pgpe(Preset::ClipUp.config()),
        "clipup-sigma" => StrategyConfig::Pgpe(PgpeConfig {
            step_scale: StepScale::Sigma,
            ..Preset::ClipUp.config()
        }),
        "supersym" => StrategyConfig::Pgpe(PgpeConfig {
            sampling: PgpeSampling::SuperSymmetric,
            samples: 4,
            ..PgpeConfig::default()
        }),
        "snes" => StrategyConfig::Snes(SnesConfig::default()),
        "cmaes" => StrategyConfig::Cmaes(CmaEsConfig::default()),
        "es" => StrategyConfig::Es(EsConfig::default()),
        "es-derandom" => StrategyConfig::Es(EsConfig::derandomized()),
        "spsa" => StrategyConfig::Spsa(SpsaConfig::default()),
        _ => return None,
    };
    Some(BbobArm {
        name: name.to_string(),
        strategy,
    })
}

/// Parses `--strategy a,b,c` into built-in arms; errors name `--strategy`.
pub fn parse_strategies(text: &str) -> Result<Vec<BbobArm>> {
    let arms = text
        .split(',')
        .map(|n| {
            built_in(n.trim()).ok_or_else(|| {
                Error::invalid(
                    "--strategy",
                    format!("unknown arm {n:?}; built in: {}", BUILT_IN.join(", ")),
                )
            })
        })
        .collect::<Result<Vec<_>>>()?;
    check_arms(&arms, "--strategy")?;
    Ok(arms)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ArmsFile {
    arms: Vec<BbobArm>,
}

/// Parses an arms file's text (`[[arms]]` tables); errors name `flag`.
pub fn parse_arms_toml(flag: &str, text: &str) -> Result<Vec<BbobArm>> {
    let file: ArmsFile =
        toml::from_str(text).map_err(|e| Error::invalid(flag, e.to_string().replace('\n', " ")))?;
    check_arms(&file.arms, flag)?;
    Ok(file.arms)
}

/// Checks names (non-empty, distinct, `[A-Za-z0-9_-]`) and strategies (valid, parameter
/// space).
pub fn check_arms(arms: &[BbobArm], flag: &str) -> Result<()> {
    if arms.is_empty() {
        return Err(Error::invalid(flag, "no arms"));
    }
    for (i, a) in arms.iter().enumerate() {
        let ok = |c: char| c.is_ascii_alphanumeric() || c == '-' || c == '_';
        if a.name.is_empty() || !a.name.chars().all(ok) {
            return Err(Error::invalid(
                flag,
                format!("arm name {:?} must be letters, digits, '-' or '_'", a.name),
            ));
        }
        if arms[..i].iter().any(|b| b.name == a.name) {
            return Err(Error::invalid(
                flag,
                format!("arm {:?} is listed twice", a.name),
            ));
        }
        check_strategy(&a.strategy)
            .map_err(|e| Error::invalid(flag, format!("arm {:?}: {e}", a.name)))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn built_ins_and_files() {
        for name in BUILT_IN {
            let a = built_in(name).unwrap();
            assert!(check_strategy(&a.strategy).is_ok(), "{name}");
        }
        let arms = parse_strategies("snes,clipup").unwrap();
        assert_eq!(
            arms[1].strategy,
            StrategyConfig::Pgpe(Preset::ClipUp.config())
        );
        let field = |r: Result<Vec<BbobArm>>| match r {
            Err(Error::InvalidConfig { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(field(parse_strategies("snes,nope")), "--strategy");
        assert_eq!(field(parse_strategies("snes,snes")), "--strategy");
        let text = "[[arms]]\nname = \"s1\"\nstrategy = { kind = \"snes\", sigma_init = 0.5 }\n";
        let arms = parse_arms_toml("--arms", text).unwrap();
        assert_eq!(
            arms[0].strategy,
            StrategyConfig::Snes(SnesConfig {
                sigma_init: 0.5,
                ..SnesConfig::default()
            })
        );
        assert_eq!(
            field(parse_arms_toml(
                "--arms",
                "[[arms]]\nname = \"a b\"\nstrategy = { kind = \"snes\" }\n"
            )),
            "--arms"
        );
        assert_eq!(
            field(parse_arms_toml(
                "--arms",
                "[[arms]]\nname = \"r\"\nstrategy = { kind = \"reinforce\" }\n"
            )),
            "--arms"
        );
        assert_eq!(field(parse_arms_toml("--arms", "arms = 3")), "--arms");
    }
}
