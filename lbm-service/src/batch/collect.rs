//! `lbm-service batch collect DIR`: every run's `summary.json` gathered into one table,
//! `DIR/batch.csv`: a row per run of the plan, `name`, `status` (its standing in the
//! batch), then the summaries' fields in the order they first appear (a nested object's
//! fields as `object.field`, lists as their JSON text), empty where a run has none.

use std::path::{Path, PathBuf};

use lbm::output::atomic;
use serde_json::Value;

use super::plan::Plan;
use super::status::{self, Queue};

/// The summary's fields, flattened one object level deep, in their order.
fn fields(json: &Value) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let Some(obj) = json.as_object() else {
        return out;
    };
    for (k, v) in obj {
        match v {
            Value::Object(inner) => {
                for (k2, v2) in inner {
                    out.push((format!("{k}.{k2}"), cell(v2)));
                }
            }
            v => out.push((k.clone(), cell(v))),
        }
    }
    out
}

/// A JSON value as a CSV cell's text: strings bare, null empty, the rest as JSON.
fn cell(v: &Value) -> String {
    match v {
        Value::Null => String::new(),
        Value::String(s) => s.clone(),
        v => v.to_string(),
    }
}

/// `text` quoted for CSV where it must be.
fn quoted(text: &str) -> String {
    if text.contains([',', '"', '\n']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// Writes `DIR/batch.csv`; returns its path and the number of rows.
pub fn collect(dir: &Path) -> Result<(PathBuf, usize), String> {
    let plan = Plan::read(dir)?;
    let queue = if plan.backend == "slurm" {
        super::slurm::queue(dir).unwrap_or_default()
    } else {
        Queue::new()
    };
    let mut columns: Vec<String> = Vec::new();
    let mut rows = Vec::new();
    for (name, standing) in status::all(dir, &plan, &queue) {
        let summary = std::fs::read_to_string(dir.join(&name).join("summary.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<Value>(&t).ok());
        let f = summary.as_ref().map(fields).unwrap_or_default();
        for (k, _) in &f {
            if !columns.contains(k) {
                columns.push(k.clone());
            }
        }
        rows.push((name, standing.name(), f));
    }
    let mut text = String::from("name,batch_status");
    for c in &columns {
        text.push(',');
        text.push_str(&quoted(c));
    }
    text.push('\n');
    for (name, standing, f) in &rows {
        text.push_str(&quoted(name));
        text.push(',');
        text.push_str(standing);
        for c in &columns {
            text.push(',');
            if let Some((_, v)) = f.iter().find(|(k, _)| k == c) {
                text.push_str(&quoted(v));
            }
        }
        text.push('\n');
    }
    let path = dir.join("batch.csv");
    atomic::write(&path, |w| std::io::Write::write_all(w, text.as_bytes()))
        .map_err(|e| e.to_string())?;
    Ok((path, rows.len()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nested_fields_are_flattened_and_cells_quoted() {
        let json: Value = serde_json::from_str(
            r#"{"status": "completed", "steps": 200, "fluidization": {"regime": "chimney", "t0_s": null}, "resumed_from_steps": [100, 150], "title": "a, \"b\""}"#,
        )
        .unwrap();
        let f = fields(&json);
        let get = |k: &str| f.iter().find(|(n, _)| n == k).map(|(_, v)| v.as_str());
        assert_eq!(get("status"), Some("completed"));
        assert_eq!(get("fluidization.regime"), Some("chimney"));
        assert_eq!(get("fluidization.t0_s"), Some(""));
        assert_eq!(get("resumed_from_steps"), Some("[100,150]"));
        assert_eq!(quoted(get("title").unwrap()), "\"a, \"\"b\"\"\"");
    }
}
