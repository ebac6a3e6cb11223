//! # Environment configuration
//!
//! [`EnvConfig`] names one benchmark and holds its configuration. In TOML it is a table
//! with a `kind` tag and the task's fields beside it:
//!
//! ```toml
//! env = { kind = "cartpole", max_steps = 200, dynamics = "pybrain2008" }
//! ```
//!
//! Unknown fields are rejected (each task config is `deny_unknown_fields`; serde keeps
//! that inside an internally tagged enum, as a test checks).

use serde::{Deserialize, Serialize};

use pgpe::policy::{Activation, PolicySpec};

use crate::cartpole::{CartPole, CartPoleConfig, Dynamics};
use crate::flexcube::{FlexCube, FlexCubeConfig, Variant};
use crate::rastrigin::{Rastrigin, RastriginConfig};
#[cfg(feature = "rigid")]
use crate::rigid::{
    arm::{Grasp, GraspConfig},
    biped::{Biped, BipedConfig},
};
use crate::ship::{Ship, ShipConfig};

/// One benchmark environment and its configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EnvConfig {
    /// Extended pole balancing (paper Section 3.1), see [`crate::cartpole`].
    Cartpole(CartPoleConfig),
    /// FlexCube walking (paper Section 3.2), see [`crate::flexcube`].
    Flexcube(FlexCubeConfig),
    /// Ship steering (paper Section 3.4), see [`crate::ship`].
    Ship(ShipConfig),
    /// The Rastrigin function as a one-step task (the super-symmetric sampling paper's
    /// test), see [`crate::rastrigin`].
    Rastrigin(RastriginConfig),
    /// Biped robust standing (paper Section 3.3), see [`crate::rigid::biped`].
    #[cfg(feature = "rigid")]
    Biped(BipedConfig),
    /// Grasping (paper Section 3.5), see [`crate::rigid::arm`].
    #[cfg(feature = "rigid")]
    Grasp(GraspConfig),
}

impl Default for EnvConfig {
    /// The cart-pole with its defaults.
    fn default() -> Self {
        EnvConfig::Cartpole(CartPoleConfig::default())
    }
}

/// One default configuration per kind, in a fixed order: the registry behind `pgpe list`
/// and the conformance tests.
pub fn all_defaults() -> Vec<EnvConfig> {
    vec![
        EnvConfig::Cartpole(CartPoleConfig::default()),
        EnvConfig::Flexcube(FlexCubeConfig::default()),
        EnvConfig::Ship(ShipConfig::default()),
        EnvConfig::Rastrigin(RastriginConfig::default()),
        #[cfg(feature = "rigid")]
        EnvConfig::Biped(BipedConfig::default()),
        #[cfg(feature = "rigid")]
        EnvConfig::Grasp(GraspConfig::default()),
    ]
}

impl EnvConfig {
    /// The controller the paper uses on this task: cart-pole linear 4 → 1 without bias
    /// (P = 4); FlexCube a Jordan network with 10 hidden units and tanh outputs (32-10-12
    /// with the paper's 20 observations: P = 462); ship linear 3 → 2 with bias and tanh
    /// outputs (P = 8); biped a Jordan network 41-20-11 (41 observations + 11 fed-back
    /// outputs, tanh: P = 1291); grasping a Jordan network 35-10-8 (P = 528).
    pub fn default_policy(&self) -> PolicySpec {
        match self {
            EnvConfig::Cartpole(_) | EnvConfig::Rastrigin(_) => PolicySpec::Linear {
                bias: false,
                output: Activation::Linear,
            },
            EnvConfig::Flexcube(_) => PolicySpec::Jordan {
                hidden: 10,
                output: Activation::Tanh,
                feedback: true,
            },
            EnvConfig::Ship(_) => PolicySpec::Linear {
                bias: true,
                output: Activation::Tanh,
            },
            #[cfg(feature = "rigid")]
            EnvConfig::Biped(_) => PolicySpec::Jordan {
                hidden: 20,
                output: Activation::Tanh,
                feedback: true,
            },
            #[cfg(feature = "rigid")]
            EnvConfig::Grasp(_) => PolicySpec::Jordan {
                hidden: 10,
                output: Activation::Tanh,
                feedback: true,
            },
        }
    }

    /// Seconds of the task's time per control step (its control rate is the inverse):
    /// cart-pole and FlexCube 0.02, ship 4, the robots their `dt`; `None` for Rastrigin,
    /// which has no time.
    pub fn control_period(&self) -> Option<f64> {
        match self {
            EnvConfig::Cartpole(_) => Some(crate::cartpole::DT),
            EnvConfig::Flexcube(_) => Some(crate::flexcube::DT),
            EnvConfig::Ship(_) => Some(crate::ship::DT),
            EnvConfig::Rastrigin(_) => None,
            #[cfg(feature = "rigid")]
            EnvConfig::Biped(c) => Some(c.dt),
            #[cfg(feature = "rigid")]
            EnvConfig::Grasp(c) => Some(c.dt),
        }
    }
}

impl pgpe::env::MakeEnv for EnvConfig {
    /// The environment; an invalid configuration is an error naming the field
    /// (`env.max_steps`).
    fn make(&self) -> pgpe::Result<Box<dyn pgpe::env::Env>> {
        Ok(match self {
            EnvConfig::Cartpole(c) => Box::new(CartPole::new(c.clone())?),
            EnvConfig::Flexcube(c) => Box::new(FlexCube::new(c.clone())?),
            EnvConfig::Ship(c) => Box::new(Ship::new(c.clone())?),
            EnvConfig::Rastrigin(c) => Box::new(Rastrigin::new(c.clone())?),
            #[cfg(feature = "rigid")]
            EnvConfig::Biped(c) => Box::new(Biped::new(c.clone())?),
            #[cfg(feature = "rigid")]
            EnvConfig::Grasp(c) => Box::new(Grasp::new(c.clone())?),
        })
    }

    /// `cartpole` (`cartpole-pybrain2008` for the historical plant), `flexcube`
    /// (`flexcube-pybrain` for the authors' variant), `ship` (`ship-quiet` without wave
    /// noise), `rastrigin-10d` (the dimension; `rastrigin-10d-shift2.5` with a shift).
    fn label(&self) -> String {
        match self {
            EnvConfig::Cartpole(c) => match c.dynamics {
                Dynamics::Correct => "cartpole".into(),
                Dynamics::Pybrain2008 => "cartpole-pybrain2008".into(),
            },
            EnvConfig::Flexcube(c) => match c.variant {
                Variant::Paper => "flexcube".into(),
                Variant::Pybrain => "flexcube-pybrain".into(),
            },
            EnvConfig::Ship(c) => if c.noise { "ship" } else { "ship-quiet" }.into(),
            EnvConfig::Rastrigin(c) if c.shift == 0.0 => format!("rastrigin-{}d", c.dim),
            EnvConfig::Rastrigin(c) => format!("rastrigin-{}d-shift{}", c.dim, c.shift),
            #[cfg(feature = "rigid")]
            EnvConfig::Biped(c) => if c.perturb { "biped" } else { "biped-still" }.into(),
            #[cfg(feature = "rigid")]
            EnvConfig::Grasp(c) => format!("grasp-phase{}", c.phase),
        }
    }

    fn validate(&self) -> pgpe::Result<()> {
        match self {
            EnvConfig::Cartpole(c) => c.validate(),
            EnvConfig::Flexcube(c) => c.validate(),
            EnvConfig::Ship(c) => c.validate(),
            EnvConfig::Rastrigin(c) => c.validate(),
            #[cfg(feature = "rigid")]
            EnvConfig::Biped(c) => c.validate(),
            #[cfg(feature = "rigid")]
            EnvConfig::Grasp(c) => c.validate(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pgpe::env::MakeEnv;

    /// The shape experiment files use: the env config as a field of a larger table.
    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct File {
        env: EnvConfig,
    }

    fn parse(text: &str) -> Result<EnvConfig, String> {
        toml::from_str::<File>(text)
            .map(|f| f.env)
            .map_err(|e| e.to_string())
    }

    #[test]
    fn kind_tag_and_defaults() {
        assert_eq!(
            parse("env = { kind = \"cartpole\" }"),
            Ok(EnvConfig::default())
        );
        assert_eq!(
            parse("env = { kind = \"cartpole\", max_steps = 1000, dynamics = \"pybrain2008\" }"),
            Ok(EnvConfig::Cartpole(CartPoleConfig {
                max_steps: 1000,
                dynamics: Dynamics::Pybrain2008,
                ..CartPoleConfig::default()
            }))
        );
        let table = "[env]\nkind = \"cartpole\"\nforce_max = 50.0\nrandom_start = false\n";
        assert_eq!(
            parse(table),
            Ok(EnvConfig::Cartpole(CartPoleConfig {
                force_max: 50.0,
                random_start: false,
                ..CartPoleConfig::default()
            }))
        );
    }

    #[test]
    fn unknown_field_is_rejected_and_named() {
        let err = parse("env = { kind = \"cartpole\", foo = 1 }").unwrap_err();
        assert!(err.contains("unknown field `foo`"), "{err}");
        let err = parse("[env]\nkind = \"cartpole\"\nmax_step = 10\n").unwrap_err();
        assert!(err.contains("unknown field `max_step`"), "{err}");
    }

    #[test]
    fn unknown_or_missing_kind_is_rejected() {
        let err = parse("env = { kind = \"cart_pole\" }").unwrap_err();
        assert!(
            err.contains("cart_pole") && err.contains("cartpole"),
            "{err}"
        );
        let err = parse("env = { max_steps = 10 }").unwrap_err();
        assert!(err.contains("kind"), "{err}");
    }

    #[test]
    fn toml_round_trip_of_every_default() {
        for config in all_defaults() {
            let text = toml::to_string(&config).unwrap();
            assert!(text.starts_with("kind = "), "{text}");
            assert_eq!(
                toml::from_str::<EnvConfig>(&text).unwrap(),
                config,
                "{text}"
            );
        }
    }

    #[test]
    fn make_label_validate() {
        let kinds: Vec<String> = all_defaults().iter().map(MakeEnv::label).collect();
        assert_eq!(
            &kinds[..4],
            ["cartpole", "flexcube", "ship", "rastrigin-10d"]
        );
        #[cfg(feature = "rigid")]
        assert_eq!(&kinds[4..], ["biped", "grasp-phase1"]);
        assert_eq!(EnvConfig::default().make().unwrap().max_steps(), 200);
        let old = EnvConfig::Cartpole(CartPoleConfig {
            dynamics: Dynamics::Pybrain2008,
            ..CartPoleConfig::default()
        });
        assert_eq!(old.label(), "cartpole-pybrain2008");
        let bad = EnvConfig::Cartpole(CartPoleConfig {
            max_steps: 0,
            ..CartPoleConfig::default()
        });
        assert!(matches!(
            bad.validate(),
            Err(pgpe::Error::InvalidConfig { field, .. }) if field == "env.max_steps"
        ));
    }

    #[test]
    fn make_names_the_field_of_an_invalid_config() {
        let bad = EnvConfig::Cartpole(CartPoleConfig {
            substeps: 0,
            ..CartPoleConfig::default()
        });
        let err = bad
            .make()
            .err()
            .expect("an invalid config makes no environment");
        assert!(err.to_string().contains("env.substeps"), "{err}");
    }

    #[test]
    fn send_sync() {
        fn send_sync_clone<T: Send + Sync + Clone>() {}
        send_sync_clone::<EnvConfig>();
    }
}
