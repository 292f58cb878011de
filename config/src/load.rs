//! Loading: built-in defaults ← TOML file ← `MOTIOND_` environment variables, merged key by
//! key by the `config` crate, then deserialized into [`Config`] (unknown keys rejected).
//!
//! Environment variables: `MOTIOND_<SECTION>__<KEY>`, e.g. `MOTIOND_PIPELINE__RATE_HZ=1000`,
//! `MOTIOND_CONTROL__TOKEN=s3cret`, `MOTIOND_WASHOUT__LOW_PASS_X__K1=0.8`. Values are parsed
//! as booleans, then integers, then floats, else kept as strings; for the free-text keys
//! ([`STRING_KEYS`]) the raw string is used as given (a token `007` stays `007`). Any
//! variable starting with `MOTIOND_` is taken as a key: a misspelt one is an error. Arrays
//! of tables (`[[host]]`) cannot be set from the environment.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use config::{Environment, File, FileFormat};

use crate::error::ConfigError;
use motiond_core::cueing::Algorithm;
use motiond_core::washout::Preset;

use crate::schema::Config;

/// Prefix of the environment variables read (followed by `_`).
pub const ENV_PREFIX: &str = "MOTIOND";
/// Separator between the section and key parts of a variable name.
pub const ENV_SEPARATOR: &str = "__";

/// The sections of the file (top-level keys), in schema order.
pub const SECTIONS: &[&str] = &[
    "geometry",
    "cueing",
    "washout",
    "centroid",
    "pipeline",
    "host",
    "host_watchdog",
    "driver",
    "safety",
    "control",
    "log",
    "record",
    "shutdown",
];

/// Keys whose environment value is taken verbatim, never parsed as a number or a boolean.
pub const STRING_KEYS: &[&str] = &[
    "cueing.algorithm",
    "washout.preset",
    "control.token",
    "log.filter",
    "record.path",
    "geometry.file",
    "control.socket",
];

/// Load the configuration: defaults, then `path` (if any), then the process environment.
/// Relative `geometry.file` and `record.path` are taken relative to the file's directory.
/// The result is not validated: call [`Config::validate`].
pub fn load(path: Option<&Path>) -> Result<Config, ConfigError> {
    let env: HashMap<String, String> = std::env::vars().collect();
    load_with_env(path, &env)
}

/// As [`load`], with `env` standing in for the process environment (for tests, and for
/// callers that want to ignore the environment: pass an empty map).
pub fn load_with_env(
    path: Option<&Path>,
    env: &HashMap<String, String>,
) -> Result<Config, ConfigError> {
    let file = match path {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| ConfigError::Read {
                path: p.to_path_buf(),
                message: e.to_string(),
            })?;
            Some((text, p.display().to_string()))
        }
        None => None,
    };
    let mut config = merge(
        file.as_ref()
            .map(|(text, origin)| (text.as_str(), origin.as_str())),
        env,
    )?;
    if let Some(dir) = path.and_then(Path::parent) {
        resolve_relative(&mut config.geometry.file, dir);
        resolve_relative(&mut config.record.path, dir);
    }
    Ok(config)
}

/// Relative paths in a configuration file are relative to the file's directory.
fn resolve_relative(path: &mut PathBuf, dir: &Path) {
    if !path.as_os_str().is_empty() && path.is_relative() && !dir.as_os_str().is_empty() {
        *path = dir.join(&*path);
    }
}

/// As [`load_with_env`], with the file's text given directly (`origin` names it in errors).
pub fn load_from_str(
    toml_text: &str,
    origin: &str,
    env: &HashMap<String, String>,
) -> Result<Config, ConfigError> {
    merge(Some((toml_text, origin)), env)
}

fn load_error(e: config::ConfigError) -> ConfigError {
    ConfigError::Load {
        message: e.to_string(),
    }
}

/// The environment variables of `env` that belong to motiond, as (dotted key, raw value).
fn motiond_vars(env: &HashMap<String, String>) -> Vec<(String, String)> {
    let prefix = format!("{}_", ENV_PREFIX.to_lowercase());
    let mut vars: Vec<(String, String)> = env
        .iter()
        .filter_map(|(k, v)| {
            let k = k.to_lowercase();
            let key = k.strip_prefix(&prefix)?;
            Some((key.replace(ENV_SEPARATOR, "."), v.clone()))
        })
        .collect();
    vars.sort();
    vars
}

/// The value of the name-valued key `section.key` from `MOTIOND_<SECTION>__<KEY>` (which
/// wins) or the file, with where it came from.
fn named_key(
    file: Option<&toml::Table>,
    env: &HashMap<String, String>,
    section: &str,
    key: &str,
) -> Option<(String, String)> {
    let dotted = format!("{section}.{key}");
    let from_env = motiond_vars(env)
        .into_iter()
        .find(|(k, _)| *k == dotted)
        .map(|(_, v)| {
            let var = format!(
                "{ENV_PREFIX}_{}{ENV_SEPARATOR}{}",
                section.to_uppercase(),
                key.to_uppercase()
            );
            (v, format!("environment variable {var}"))
        });
    let from_file = file
        .and_then(|t| t.get(section))
        .and_then(|w| w.get(key))
        .map(|v| (v.as_str().unwrap_or_default().to_owned(), "file".to_owned()));
    from_env.or(from_file)
}

/// The washout preset named by the file's `[washout] preset` or `MOTIOND_WASHOUT__PRESET`
/// (the environment wins), else the default one.
fn washout_preset(
    file: Option<&toml::Table>,
    env: &HashMap<String, String>,
) -> Result<Preset, ConfigError> {
    match named_key(file, env, "washout", "preset") {
        None => Ok(Preset::default()),
        Some((name, origin)) => Preset::from_name(&name).ok_or_else(|| ConfigError::Load {
            message: format!(
                "washout.preset ({origin}): unknown preset `{name}` (expected one of {})",
                Preset::ALL.map(|p| p.name()).join(", ")
            ),
        }),
    }
}

/// `[cueing] algorithm` (or `MOTIOND_CUEING__ALGORITHM`) checked by name, so that a misspelt
/// algorithm is reported with the key and the known names.
fn check_algorithm(
    file: Option<&toml::Table>,
    env: &HashMap<String, String>,
) -> Result<(), ConfigError> {
    match named_key(file, env, "cueing", "algorithm") {
        Some((name, origin)) if Algorithm::from_name(&name).is_none() => Err(ConfigError::Load {
            message: format!(
                "cueing.algorithm ({origin}): unknown cueing algorithm `{name}` (expected one \
                 of {})",
                Algorithm::names()
            ),
        }),
        _ => Ok(()),
    }
}

fn merge(file: Option<(&str, &str)>, env: &HashMap<String, String>) -> Result<Config, ConfigError> {
    let table = match file {
        // Parse once with `toml` first: its syntax errors carry line and column.
        Some((text, origin)) => {
            Some(text.parse::<toml::Table>().map_err(|e| ConfigError::Load {
                message: format!("{origin}: {e}"),
            })?)
        }
        None => None,
    };
    // The preset gives the washout's defaults; the file's and the environment's keys
    // override them one by one.
    let preset = washout_preset(table.as_ref(), env)?;
    check_algorithm(table.as_ref(), env)?;
    let base = Config {
        washout: preset.params(),
        ..Config::default()
    };
    let defaults = config::Config::try_from(&base).map_err(load_error)?;
    let mut builder = config::Config::builder().add_source(defaults);
    if let Some((text, _)) = file {
        builder = builder.add_source(File::from_str(text, FileFormat::Toml));
    }
    let env_map: config::Map<String, String> =
        env.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
    builder = builder.add_source(
        Environment::with_prefix(ENV_PREFIX)
            .prefix_separator("_")
            .separator(ENV_SEPARATOR)
            .try_parsing(true)
            .source(Some(env_map)),
    );
    let vars = motiond_vars(env);
    for (key, _) in &vars {
        let section = key.split('.').next().unwrap_or_default();
        if !SECTIONS.contains(&section) || !key.contains('.') {
            return Err(ConfigError::Load {
                message: format!(
                    "environment variable {}_{}: `{key}` is not a configuration key \
                     (expected {}_<SECTION>{}<KEY> with a section among {})",
                    ENV_PREFIX,
                    key.to_uppercase().replace('.', ENV_SEPARATOR),
                    ENV_PREFIX,
                    ENV_SEPARATOR,
                    SECTIONS.join(", ")
                ),
            });
        }
    }
    // `rate_hz = 29.6` must not become 30 unsaid.
    crate::integers::check(table.as_ref(), &vars)?;
    for (key, raw) in vars.iter().cloned() {
        if STRING_KEYS.contains(&key.as_str()) {
            builder = builder.set_override(key, raw).map_err(load_error)?;
        }
    }
    let merged = builder.build().map_err(load_error)?;
    let origin = match (file, vars.is_empty()) {
        (Some((_, o)), true) => o.to_owned(),
        (Some((_, o)), false) => format!("{o} and {ENV_PREFIX}_ environment variables"),
        (None, _) => format!("{ENV_PREFIX}_ environment variables"),
    };
    merged
        .try_deserialize::<Config>()
        .map_err(|e| ConfigError::Load {
            message: format!("{origin}: {e}"),
        })
}
