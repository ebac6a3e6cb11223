//! The one way in for configuration: experiment files (with one-line errors that name the
//! file, line and field) and `pgpe train`'s flags, both read into an [`Experiment`].

use std::path::Path;

use anyhow::{Context, Result, anyhow, bail};
use pgpe::experiment::ExperimentConfig;
use pgpe_envs::EnvConfig;
use pgpe_envs::curriculum::{CurriculumConfig, parse_experiment_toml};
use serde::Deserialize;

/// An experiment over the benchmark environments.
pub type Experiment = ExperimentConfig<EnvConfig>;

/// Line and column (1-based) of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
    (line, col)
}

/// The key of the `key = value` whose value starts at `offset`, if any.
fn key_before(text: &str, offset: usize) -> Option<&str> {
    let before = text[..offset.min(text.len())].trim_end();
    let before = before.strip_suffix('=')?.trim_end();
    let start = before
        .rfind(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '-'))
        .map_or(0, |i| i + 1);
    let key = &before[start..];
    (!key.is_empty()).then_some(key)
}

/// One line for a TOML error: `path:line:col: `key`: message`. `table` names the table
/// the error is inside, if any (`curriculum`), to prefix the key with.
fn one_line(e: &toml::de::Error, text: &str, path: &Path, table: Option<&str>) -> anyhow::Error {
    let msg = e.message().trim().replace('\n', " ");
    let Some(span) = e.span() else {
        return anyhow!("{}: {msg}", path.display());
    };
    let (line, col) = line_col(text, span.start);
    let key = match (table, key_before(text, span.start)) {
        // `curriculum = 3`: the key is the table itself
        (Some(t), Some(k)) if k != t => Some(format!("{t}.{k}")),
        (Some(t), _) => Some(t.to_string()),
        (None, k) => k.map(str::to_string),
    };
    match key {
        Some(key) => anyhow!("{}:{line}:{col}: `{key}`: {msg}", path.display()),
        None => anyhow!("{}:{line}:{col}: {msg}", path.display()),
    }
}

/// Reads and parses an experiment file (not yet validated), with its optional
/// `[curriculum]` table taken out (the experiment itself rejects unknown keys).
pub fn load_experiment(path: &Path) -> Result<(Experiment, Option<CurriculumConfig>)> {
    let text = std::fs::read_to_string(path).with_context(|| format!("{}", path.display()))?;
    parse_experiment(&text, path)
}

/// [`load_experiment`] on text; errors keep the line and column in `text`.
fn parse_experiment(text: &str, path: &Path) -> Result<(Experiment, Option<CurriculumConfig>)> {
    parse_experiment_toml(text).map_err(|e| one_line(&e.error, text, path, e.table))
}

const TOP_LEVEL: [&str; 6] = [
    "init",
    "window",
    "record_every",
    "name",
    "eval_every",
    "eval_episodes",
];

fn parse_value(text: &str) -> toml::Value {
    toml::from_str::<toml::Table>(&format!("v = {text}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(text.to_string()))
}

fn sub_table<'a>(t: &'a mut toml::Table, key: &str) -> &'a mut toml::Table {
    t.entry(key)
        .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        .as_table_mut()
        .expect("sub-tables are created as tables")
}

/// What `pgpe train` was given to build its experiment from.
pub struct TrainFlags<'a> {
    /// `--env`: the environment kind.
    pub env: &'a str,
    /// `--strategy`: the strategy kind (also the arm's label).
    pub strategy: &'a str,
    /// `--episodes`.
    pub episodes: u64,
    /// `--seed`.
    pub seed: u64,
    /// Every `--set KEY=VALUE`, in order.
    pub sets: &'a [String],
}

/// The one-arm, one-run experiment that `pgpe train` runs: the flags as the TOML table an
/// experiment file would hold (`--set` keys as its fields; without `policy.kind` the
/// environment's own controller), read into the same [`Experiment`] and validated.
/// `--seed` and `--episodes` are set on the parsed experiment (their whole `u64` range:
/// TOML integers stop at 2⁶³ − 1); an error in a `--set` value names its key.
pub fn experiment_from_flags(args: &TrainFlags<'_>) -> Result<Experiment> {
    let mut root = toml::Table::new();
    root.insert("name".into(), "train".into());
    root.insert("runs".into(), 1.into());
    // placeholders, replaced after parsing
    root.insert("seed".into(), 0.into());
    root.insert("episodes".into(), 1.into());
    sub_table(&mut root, "env").insert("kind".into(), args.env.to_string().into());
    let mut strategy = toml::Table::new();
    strategy.insert("kind".into(), args.strategy.to_string().into());
    for set in args.sets {
        let (key, value) = set
            .split_once('=')
            .ok_or_else(|| anyhow!("--set {set:?}: expected KEY=VALUE"))?;
        let (key, value) = (key.trim(), parse_value(value.trim()));
        match set_scope(key) {
            (Scope::Env, field) => sub_table(&mut root, "env").insert(field.into(), value),
            (Scope::Policy, field) => sub_table(&mut root, "policy").insert(field.into(), value),
            (Scope::Top, field) => root.insert(field.into(), value),
            (Scope::Strategy, "") => bail!("--set {set:?}: empty key"),
            (Scope::Strategy, field) => strategy.insert(field.into(), value),
        };
    }
    // Without `policy.kind` the environment's own controller (`EnvConfig::default_policy`)
    // fills in what `policy.*` did not set.
    if !sub_table(&mut root, "policy").contains_key("kind") {
        let mut env_root = toml::Table::new();
        env_root.insert("env".into(), sub_table(&mut root, "env").clone().into());
        let env: EnvOnly = from_table(&env_root, args.sets, "--env/--set env.*")?;
        let policy = sub_table(&mut root, "policy");
        for (key, value) in toml::Table::try_from(env.env.default_policy())? {
            policy.entry(key).or_insert(value);
        }
    }
    let mut arm = toml::Table::new();
    arm.insert("label".into(), args.strategy.to_string().into());
    arm.insert("strategy".into(), strategy.into());
    root.insert("arms".into(), toml::Value::Array(vec![arm.into()]));
    let mut cfg: Experiment = from_table(&root, args.sets, "--env/--strategy/--set")?;
    cfg.seed = args.seed;
    cfg.episodes = args.episodes;
    cfg.validate().context("--env/--strategy/--set")?;
    Ok(cfg)
}

/// Only the `env` table, to read the environment before the controller is chosen.
#[derive(Deserialize)]
struct EnvOnly {
    env: EnvConfig,
}

/// Where a `--set` key goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Scope {
    /// The top level of the experiment (`init`, `window`, …).
    Top,
    /// `env.FIELD`.
    Env,
    /// `policy.FIELD`.
    Policy,
    /// The arm's strategy (`strategy.FIELD` or a bare field).
    Strategy,
}

/// The scope of a `--set` key and its field within it.
fn set_scope(key: &str) -> (Scope, &str) {
    if let Some(field) = key.strip_prefix("env.") {
        (Scope::Env, field)
    } else if let Some(field) = key.strip_prefix("policy.") {
        (Scope::Policy, field)
    } else if TOP_LEVEL.contains(&key) {
        (Scope::Top, key)
    } else {
        (
            Scope::Strategy,
            key.strip_prefix("strategy.").unwrap_or(key),
        )
    }
}

/// The scope of the table a TOML document (as `toml::to_string` writes it) is in at
/// `offset`: the last `[header]` before it.
fn scope_at(text: &str, offset: usize) -> Scope {
    let header = text[..offset.min(text.len())]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['));
    match header.map(|h| h.trim_matches(|c| c == '[' || c == ']')) {
        None => Scope::Top,
        Some("env") => Scope::Env,
        Some("policy") => Scope::Policy,
        Some(_) => Scope::Strategy,
    }
}

/// Reads `table` into `T`; an error at a value given by `--set` names that key
/// (`--set learning_rate: invalid type: …`), any other is prefixed with `flags`. The key is found from the error's place in
/// the table written as TOML, or else (the tagged tables, whose errors point at the table)
/// as the last `--set` without which the error goes away or changes.
fn from_table<T: serde::de::DeserializeOwned>(
    table: &toml::Table,
    sets: &[String],
    flags: &str,
) -> Result<T> {
    let text = toml::to_string(table)?;
    let err = match toml::from_str(&text) {
        Ok(value) => return Ok(value),
        Err(e) => e,
    };
    let msg = err.message().trim().replace('\n', " ");
    let keys = || {
        sets.iter()
            .rev()
            .filter_map(|set| set.split_once('=').map(|(k, _)| k.trim()))
    };
    let at_span = err.span().and_then(|span| {
        let field = key_before(&text, span.start)?;
        let scope = scope_at(&text, span.start);
        keys().find(|k| set_scope(k) == (scope, field))
    });
    let key = at_span.or_else(|| {
        keys().find(|k| {
            let Some(rest) = without_key(table, k) else {
                return false;
            };
            let again = toml::to_string(&rest)
                .ok()
                .map(|t| toml::from_str::<T>(&t).map(|_| ()));
            match again {
                Some(Ok(())) => true,
                Some(Err(e)) => e.message().trim().replace('\n', " ") != msg,
                None => false,
            }
        })
    });
    match key {
        Some(key) => Err(anyhow!("--set {key}: {msg}")),
        None => Err(anyhow!("{flags}: {msg}")),
    }
}

/// `table` without the field a `--set` key sets, or `None` if it has no such field.
fn without_key(table: &toml::Table, key: &str) -> Option<toml::Table> {
    let mut rest = table.clone();
    let (scope, field) = set_scope(key);
    let holder = match scope {
        Scope::Top => &mut rest,
        Scope::Env => rest.get_mut("env")?.as_table_mut()?,
        Scope::Policy => rest.get_mut("policy")?.as_table_mut()?,
        Scope::Strategy => rest
            .get_mut("arms")?
            .as_array_mut()?
            .first_mut()?
            .as_table_mut()?
            .get_mut("strategy")?
            .as_table_mut()?,
    };
    holder.remove(field)?;
    Some(rest)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every experiment file the repository ships reads and validates, its curriculum
    /// too (a file nobody ran since a field changed would fail only in a user's hands).
    #[test]
    fn every_shipped_experiment_file_loads_and_validates() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments");
        let mut seen = 0;
        for dir in [root.clone(), root.join("tuning")] {
            for entry in std::fs::read_dir(&dir).unwrap() {
                let path = entry.unwrap().path();
                if path.extension().is_none_or(|e| e != "toml") {
                    continue;
                }
                let (cfg, curriculum) =
                    load_experiment(&path).unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
                cfg.validate()
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                if let Some(c) = curriculum {
                    c.stages(&cfg)
                        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                }
                seen += 1;
            }
        }
        assert!(seen > 20, "{seen} files");
    }

    #[test]
    fn line_and_column() {
        assert_eq!(line_col("ab\ncd", 0), (1, 1));
        assert_eq!(line_col("ab\ncd", 4), (2, 2));
        let t = "runs = \"x\"\nenv = { kind = 3 }";
        assert_eq!(key_before(t, 7), Some("runs"));
        assert_eq!(key_before(t, t.len() - 3), Some("kind"));
        assert_eq!(key_before(t, 0), None);
    }

    const BASE: &str = "name = \"x\"\nenv = { kind = \"grasp\" }\n[[arms]]\nlabel = \"a\"\n";

    #[test]
    fn curriculum_table_is_taken_out() {
        let p = Path::new("f.toml");
        let (cfg, c) = parse_experiment(BASE, p).unwrap();
        assert_eq!((cfg.name.as_str(), c), ("x", None));
        let text = format!("{BASE}[curriculum]\nphases = [2, 3]\n");
        let (_, c) = parse_experiment(&text, p).unwrap();
        let c = c.unwrap();
        assert_eq!((c.phases, c.test_episodes), (vec![2, 3], 100));
        let text = format!("{BASE}[curriculum]\n");
        assert_eq!(
            parse_experiment(&text, p).unwrap().1,
            Some(CurriculumConfig::default())
        );
    }

    #[test]
    fn the_curriculum_experiment_files_load_and_validate() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments");
        for name in ["grasp_curriculum.toml", "grasp_curriculum_quick.toml"] {
            let (cfg, c) = load_experiment(&root.join(name)).unwrap();
            let c = c.unwrap_or_else(|| panic!("{name}: no [curriculum]"));
            assert_eq!(c, CurriculumConfig::default(), "{name}");
            cfg.validate().unwrap();
            c.stages(&cfg).unwrap();
        }
    }

    #[test]
    fn errors_keep_line_and_field() {
        let p = Path::new("f.toml");
        let text = format!("{BASE}[curriculum]\nphases = \"all\"\n");
        let e = parse_experiment(&text, p).unwrap_err().to_string();
        assert!(e.starts_with("f.toml:6:10: `curriculum.phases`:"), "{e}");
        let text = format!("{BASE}[curriculum]\nphase = [1]\n");
        let e = parse_experiment(&text, p).unwrap_err().to_string();
        assert!(e.contains("f.toml:6:") && e.contains("phase"), "{e}");
        let text = format!("runs = \"two\"\n{BASE}[curriculum]\n");
        let e = parse_experiment(&text, p).unwrap_err().to_string();
        assert!(e.starts_with("f.toml:1:8: `runs`:"), "{e}");
        let text = format!("{BASE}bogus = 1\n");
        let e = parse_experiment(&text, p).unwrap_err().to_string();
        assert!(e.contains("bogus"), "{e}");
    }

    fn train(sets: &[&str], seed: u64, episodes: u64) -> Result<Experiment> {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        experiment_from_flags(&TrainFlags {
            env: "cartpole",
            strategy: "pgpe",
            episodes,
            seed,
            sets: &sets,
        })
    }

    #[test]
    fn a_bad_set_value_names_its_key() {
        let cases: [(&[&str], &str); 5] = [
            (&["learning_rate=abc"], "--set learning_rate: "),
            (&["strategy.samples=abc"], "--set strategy.samples: "),
            (&["env.max_steps=abc"], "--set env.max_steps: "),
            (&["window=abc"], "--set window: "),
            (
                &["policy.kind=jordan", "policy.hidden=abc"],
                "--set policy.hidden: ",
            ),
        ];
        for (sets, key) in cases {
            let e = format!("{:#}", train(sets, 1, 100).unwrap_err());
            assert!(e.starts_with(key), "{sets:?}: {e}");
        }
        // an error no --set caused keeps the flags' prefix
        let e = format!("{:#}", train(&[], 1, 0).unwrap_err());
        assert!(e.starts_with("--env/--strategy/--set: "), "{e}");
    }

    #[test]
    fn seeds_and_budgets_take_the_whole_u64_range() {
        for seed in [1 << 63, u64::MAX] {
            assert_eq!(train(&[], seed, 100).unwrap().seed, seed);
        }
        let cfg = train(&["record_every=1000000000000000000"], 2010, u64::MAX).unwrap();
        assert_eq!(cfg.episodes, u64::MAX);
        // what the flags build, also when --set replaces --env
        let cfg = train(&["env.kind=ship"], 2010, 100).unwrap();
        assert_eq!(pgpe::env::MakeEnv::label(&cfg.env), "ship");
    }

    /// Bounded-time fuzzing of the two loaders a user feeds by hand: experiment files
    /// (the paper's and the smoke experiment, with fields set to edge values, lines
    /// dropped or the text cut anywhere) and saved controllers (bytes replaced or the text
    /// cut). Whatever parses is validated; nothing may panic.
    mod fuzz {
        use super::*;
        use pgpe::output::SavedController;
        use proptest::prelude::*;

        const FILES: [&str; 4] = [
            include_str!("../../../experiments/smoke.toml"),
            include_str!("../../../experiments/fig08_ship_table1.toml"),
            include_str!("../../../experiments/grasp_curriculum_quick.toml"),
            include_str!("../../../experiments/fig02_flexcube_quick.toml"),
        ];
        const SAVED: &str = include_str!("../../pgpe-envs/tests/data/grasp_phase1.json");

        /// Where an edit goes: a top-level key, a field of the first strategy, of the
        /// environment or of the policy.
        const KEYS: [(&str, &str); 22] = [
            ("", "runs"),
            ("", "episodes"),
            ("", "record_every"),
            ("", "window"),
            ("", "seed"),
            ("", "checkpoint_every"),
            ("strategy", "samples"),
            ("strategy", "learning_rate"),
            ("strategy", "sigma_init"),
            ("strategy", "sigma_min"),
            ("strategy", "sigma_max"),
            ("strategy", "reuse_window"),
            ("strategy", "max_speed"),
            ("strategy", "momentum"),
            ("strategy", "numbers"),
            ("strategy", "kind"),
            ("env", "max_steps"),
            ("env", "kind"),
            ("env", "phase"),
            ("policy", "hidden"),
            ("policy", "kind"),
            ("strategy", "batch_size"),
        ];
        const VALUES: [&str; 18] = [
            "0",
            "-1",
            "1",
            "3",
            "0.5",
            "18446744073709551615",
            "9223372036854775807",
            "4294967297",
            "16777217",
            "1e308",
            "-1e308",
            "nan",
            "inf",
            "\"\"",
            "\"f32\"",
            "\"es\"",
            "[]",
            "{}",
        ];

        /// `text` with `key = value` set in its place (a new line for a top-level key,
        /// inside the first `{ … }` of the table's line otherwise).
        fn edit(text: &str, (table, key): (&str, &str), value: &str) -> String {
            if table.is_empty() {
                return format!("{key} = {value}\n{text}");
            }
            let marker = format!("{table} = {{");
            match text.find(&marker) {
                Some(at) => {
                    let at = at + marker.len();
                    format!("{} {key} = {value},{}", &text[..at], &text[at..])
                }
                None => text.to_string(),
            }
        }

        /// The longest prefix of `text` of at most `n` bytes that ends on a character.
        fn cut(text: &str, n: usize) -> &str {
            let mut n = n.min(text.len());
            while !text.is_char_boundary(n) {
                n -= 1;
            }
            &text[..n]
        }

        fn load_and_validate(text: &str) {
            if let Ok((cfg, curriculum)) = parse_experiment(text, Path::new("fuzz.toml")) {
                let _ = cfg.validate();
                if let Some(c) = curriculum {
                    let _ = c.stages(&cfg);
                }
            }
        }

        proptest! {
            // a fixed seed: the same cases on every run, no regression files
            #![proptest_config(ProptestConfig {
                cases: 300,
                rng_seed: proptest::test_runner::RngSeed::Fixed(2010),
                failure_persistence: None,
                ..ProptestConfig::default()
            })]

            #[test]
            fn no_experiment_text_panics(
                file in 0..FILES.len(),
                edits in proptest::collection::vec((0..KEYS.len(), 0..VALUES.len()), 0..4),
                drop_line in proptest::option::of(0usize..60),
                keep in proptest::option::of(0usize..4000),
            ) {
                let mut text = FILES[file].to_string();
                for (k, v) in edits {
                    text = edit(&text, KEYS[k], VALUES[v]);
                }
                if let Some(d) = drop_line {
                    text = text
                        .lines()
                        .enumerate()
                        .filter(|(i, _)| *i != d)
                        .map(|(_, l)| format!("{l}\n"))
                        .collect();
                }
                if let Some(n) = keep {
                    text = cut(&text, n).to_string();
                }
                let outcome = std::panic::catch_unwind(|| load_and_validate(&text));
                prop_assert!(outcome.is_ok(), "panicked on:\n{}", text);
            }

            #[test]
            fn no_saved_controller_text_panics(
                at in 0usize..2000,
                with in proptest::sample::select(vec![
                    "", "0", "-", "1e999", "null", "\"NaN\"", "[]", "{}", "\"", "99999999999",
                ]),
                keep in proptest::option::of(0usize..2000),
            ) {
                let at = cut(SAVED, at).len();
                let mut text = format!("{}{with}{}", &SAVED[..at], &SAVED[at..]);
                if let Some(n) = keep {
                    text = cut(&text, n).to_string();
                }
                let dir = tempfile::tempdir().unwrap();
                let path = dir.path().join("c.json");
                std::fs::write(&path, &text).unwrap();
                let outcome = std::panic::catch_unwind(|| {
                    if let Ok(saved) = SavedController::<EnvConfig>::load(&path) {
                        let _ = saved.validate();
                    }
                });
                prop_assert!(outcome.is_ok(), "panicked on:\n{}", text);
            }
        }
    }
}
