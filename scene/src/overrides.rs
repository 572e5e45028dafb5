//! Overrides of a scene's keys by dotted name (`"run.steps" = 200`), applied to the scene's
//! TOML before it is parsed, so that an overridden scene is validated exactly as a file
//! holding those values would be: an unknown key or a value of the wrong type is refused by
//! the schema (`deny_unknown_fields`) with the key, as in a file.

use toml::{Table, Value};

/// Why an override could not be applied.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum OverrideError {
    /// The dotted key is empty or has an empty part (`"run..steps"`).
    #[error("override key `{key}` is not a dotted scene key; fix: write it as `table.key`, e.g. `run.steps`")]
    Malformed {
        /// The key as written.
        key: String,
    },
    /// A part of the key before the last one names a value that is not a table.
    #[error(
        "override key `{key}`: `{prefix}` is of type {found} in the scene, not a table; fix: \
         override `{prefix}` itself, or a key of an existing table"
    )]
    NotATable {
        /// The key as written.
        key: String,
        /// The part of the key that is not a table.
        prefix: String,
        /// The TOML type found there.
        found: &'static str,
    },
}

/// Sets `key` (dotted, e.g. `fluid.guards.max_mach`) to `value` in `table`, creating the
/// tables on its way that the scene leaves out (a default section such as `[output]`).
pub fn apply(table: &mut Table, key: &str, value: Value) -> Result<(), OverrideError> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.trim().is_empty()) {
        return Err(OverrideError::Malformed { key: key.into() });
    }
    let (last, path) = parts.split_last().expect("split yields at least one part");
    let mut here = table;
    for (k, part) in path.iter().enumerate() {
        let entry = here
            .entry(part.to_string())
            .or_insert_with(|| Value::Table(Table::new()));
        here = match entry {
            Value::Table(t) => t,
            other => {
                return Err(OverrideError::NotATable {
                    key: key.into(),
                    prefix: parts[..=k].join("."),
                    found: other.type_str(),
                })
            }
        };
    }
    here.insert(last.to_string(), value);
    Ok(())
}

/// Applies every override of `set`, in order.
pub fn apply_all<'a>(
    table: &mut Table,
    set: impl IntoIterator<Item = (&'a String, &'a Value)>,
) -> Result<(), OverrideError> {
    set.into_iter()
        .try_for_each(|(k, v)| apply(table, k, v.clone()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> Table {
        text.parse().expect("toml")
    }

    #[test]
    fn an_override_replaces_a_key_and_creates_missing_tables() {
        let mut t = table("[run]\nsteps = 4000\n");
        apply(&mut t, "run.steps", Value::Integer(200)).unwrap();
        apply(&mut t, "output.checkpoint_every_steps", Value::Integer(50)).unwrap();
        assert_eq!(t["run"]["steps"].as_integer(), Some(200));
        assert_eq!(t["output"]["checkpoint_every_steps"].as_integer(), Some(50));
    }

    #[test]
    fn a_key_through_a_value_or_with_an_empty_part_is_refused_by_name() {
        let mut t = table("[run]\nsteps = 4000\n");
        let e = apply(&mut t, "run.steps.x", Value::Integer(1)).unwrap_err();
        assert!(
            e.to_string().contains("`run.steps` is of type integer"),
            "{e}"
        );
        for bad in ["", "run..steps", ".steps", "run."] {
            assert_eq!(
                apply(&mut t, bad, Value::Integer(1)),
                Err(OverrideError::Malformed { key: bad.into() })
            );
        }
    }
}
