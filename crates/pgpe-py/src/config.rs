//! # Settings from Python keywords
//!
//! The keywords of `pgpe.PGPE(…, **fields)` arrive as one JSON object and are read by
//! the library's own `Deserialize` of [`StrategyConfig`] (tag `kind`, a `preset`, every
//! field optional with the paper's default, unknown fields refused), the path the TOML
//! experiment files take. A value serde refuses is traced to its keyword (the one whose
//! removal lets the rest through), so the `ValueError` names the field.

use pgpe::strategy::StrategyConfig;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use serde_json::{Map, Value};

/// serde_json's message without its ` at line 1 column 17` tail (the object is ours).
pub(crate) fn message(e: &serde_json::Error) -> String {
    let s = e.to_string();
    match s.rfind(" at line ") {
        Some(i) => s[..i].to_string(),
        None => s,
    }
}

/// Reads `T` from a JSON object of settings `fields` plus `extra` entries (the `kind`
/// tag); a refused value raises `ValueError` naming its keyword.
pub(crate) fn read_named<T: serde::de::DeserializeOwned>(
    fields_json: &str,
    extra: &[(&str, Value)],
) -> PyResult<T> {
    read_named_in("", fields_json, extra)
}

/// [`read_named`] for the settings of a table inside another: the `ValueError` names the
/// keyword with `prefix` before it (`curriculum.` gives `curriculum.phases`).
pub(crate) fn read_named_in<T: serde::de::DeserializeOwned>(
    prefix: &str,
    fields_json: &str,
    extra: &[(&str, Value)],
) -> PyResult<T> {
    let fields: Map<String, Value> = serde_json::from_str(fields_json)
        .map_err(|e| PyValueError::new_err(format!("settings: {}", message(&e))))?;
    let with = |entries: &mut dyn Iterator<Item = (String, Value)>| {
        let mut obj: Map<String, Value> = extra
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect();
        obj.extend(entries);
        serde_json::from_value::<T>(Value::Object(obj))
    };
    let all = match with(&mut fields.clone().into_iter()) {
        Ok(v) => return Ok(v),
        Err(e) => e,
    };
    let named = |k: &str, e: &serde_json::Error| {
        PyValueError::new_err(format!("invalid value for `{prefix}{k}`: {}", message(e)))
    };
    // The keyword whose removal lets the rest through (or only misses it) is the culprit.
    for k in fields.keys() {
        let mut rest = fields
            .iter()
            .filter(|(j, _)| *j != k)
            .map(|(j, v)| (j.clone(), v.clone()));
        match with(&mut rest) {
            Ok(_) => return Err(named(k, &all)),
            Err(e) if e.to_string().contains(&format!("missing field `{k}`")) => {
                return Err(named(k, &all));
            }
            Err(_) => {}
        }
    }
    // Several bad keywords: the first one refused on its own.
    for (k, v) in &fields {
        if let Err(e) = with(&mut std::iter::once((k.clone(), v.clone())))
            && !e.to_string().contains("missing field")
        {
            return Err(named(k, &e));
        }
    }
    Err(PyValueError::new_err(match prefix.strip_suffix('.') {
        Some(table) => format!("invalid value for `{table}`: {}", message(&all)),
        None => message(&all),
    }))
}

/// The strategy of kind `kind` from the keywords in `fields_json`, checked by the
/// settings' own `validate` (errors name the field as the keyword is spelled).
pub(crate) fn strategy_config(kind: &str, fields_json: &str) -> PyResult<StrategyConfig> {
    let cfg: StrategyConfig = read_named(fields_json, &[("kind", Value::from(kind))])?;
    match &cfg {
        StrategyConfig::Pgpe(c) => c.validate(),
        StrategyConfig::Spsa(c) => c.validate(),
        StrategyConfig::Es(c) => c.validate(),
        StrategyConfig::Reinforce(c) => c.validate(),
        StrategyConfig::Enac(c) => c.validate(),
        StrategyConfig::Snes(c) => c.validate(),
        StrategyConfig::Cmaes(c) => c.validate(),
    }
    .map_err(crate::to_py)?;
    Ok(cfg)
}

/// The resolved settings of `kind` with `fields_json` applied, as a JSON object (what
/// `pgpe list` shows; a preset is resolved into its field values).
#[pyfunction]
#[pyo3(signature = (kind, fields_json = "{}"))]
pub(crate) fn strategy_defaults(kind: &str, fields_json: &str) -> PyResult<String> {
    let cfg = strategy_config(kind, fields_json)?;
    serde_json::to_string(&cfg).map_err(|e| PyValueError::new_err(e.to_string()))
}
