//! `--set key.path=value` overrides, applied onto a config's JSON value before it is
//! deserialised.
//!
//! The path is dotted object keys (array elements by index, `gaps.3`); the value is
//! JSON (`27`, `true`, `null`, `{"lane": 0, …}`, `"text"`) or, if it does not parse as
//! JSON, a bare string (`lane_change.model=scripted`). Every key on the path must
//! already exist: the value being changed is a complete serialised config, so a key
//! that is not there is a typo, and the error names it.

use serde_json::Value;
use thiserror::Error;

/// Why an override could not be applied.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum OverrideError {
    #[error("--set {0:?}: expected key.path=value")]
    Syntax(String),
    #[error("unknown key {0:?}")]
    UnknownKey(String),
    #[error("{0:?} is not an object or array here (it is null or a number); set it whole, e.g. {0}={{…}}")]
    NotAContainer(String),
}

/// Applies one `key.path=value` assignment to `root`.
pub fn apply(root: &mut Value, assignment: &str) -> Result<(), OverrideError> {
    let (path, raw) = assignment
        .split_once('=')
        .filter(|(path, _)| !path.trim().is_empty())
        .ok_or_else(|| OverrideError::Syntax(assignment.to_string()))?;
    let path = path.trim();
    let value = serde_json::from_str(raw.trim()).unwrap_or_else(|_| Value::String(raw.to_string()));
    let mut current = root;
    let mut walked = String::new();
    for segment in path.split('.') {
        if !walked.is_empty() {
            walked.push('.');
        }
        walked.push_str(segment);
        current = match current {
            Value::Object(map) => map
                .get_mut(segment)
                .ok_or_else(|| OverrideError::UnknownKey(walked.clone()))?,
            Value::Array(items) => segment
                .parse::<usize>()
                .ok()
                .and_then(|k| items.get_mut(k))
                .ok_or_else(|| OverrideError::UnknownKey(walked.clone()))?,
            _ => {
                let parent = walked
                    .rsplit_once('.')
                    .map_or(String::new(), |(p, _)| p.to_string());
                return Err(OverrideError::NotAContainer(parent));
            }
        };
    }
    *current = value;
    Ok(())
}

/// Dotted paths of the object keys in `input` that `known` does not have (depth
/// first, in `input`'s order).
pub fn unknown_keys(input: &Value, known: &Value) -> Vec<String> {
    let mut out = Vec::new();
    collect_unknown(input, known, "", &mut out);
    out
}

fn collect_unknown(input: &Value, known: &Value, prefix: &str, out: &mut Vec<String>) {
    let join = |key: &str| {
        if prefix.is_empty() {
            key.to_string()
        } else {
            format!("{prefix}.{key}")
        }
    };
    match (input, known) {
        (Value::Object(a), Value::Object(b)) => {
            for (key, value) in a {
                match b.get(key) {
                    Some(k) => collect_unknown(value, k, &join(key), out),
                    None => out.push(join(key)),
                }
            }
        }
        (Value::Array(a), Value::Array(b)) => {
            for (k, (x, y)) in a.iter().zip(b).enumerate() {
                collect_unknown(x, y, &join(&k.to_string()), out);
            }
        }
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn a_dotted_path_sets_a_nested_value_parsed_as_json() {
        let mut v = json!({"human": {"v0": 25.0, "lane": 0}, "gaps": [1, 2]});
        apply(&mut v, "human.v0=27").unwrap();
        apply(&mut v, "gaps.1=5.5").unwrap();
        apply(&mut v, "human.lane=\"x\"").unwrap();
        assert_eq!(
            v,
            json!({"human": {"v0": 27, "lane": "x"}, "gaps": [1, 5.5]})
        );
    }

    #[test]
    fn a_value_that_is_not_json_is_a_string() {
        let mut v = json!({"model": "mobil"});
        apply(&mut v, "model=scripted").unwrap();
        assert_eq!(v["model"], "scripted");
    }

    #[test]
    fn an_unknown_key_is_an_error_naming_it() {
        let mut v = json!({"human": {"v0": 25.0}});
        assert_eq!(
            apply(&mut v, "human.v1=3"),
            Err(OverrideError::UnknownKey("human.v1".into()))
        );
        assert_eq!(
            apply(&mut v, "robot.v=3"),
            Err(OverrideError::UnknownKey("robot".into()))
        );
        assert!(
            matches!(apply(&mut v, "human.v0.x=1"), Err(OverrideError::NotAContainer(p)) if p == "human.v0")
        );
        assert!(matches!(
            apply(&mut v, "novalue"),
            Err(OverrideError::Syntax(_))
        ));
    }

    #[test]
    fn unknown_keys_lists_what_the_known_value_lacks() {
        let input = json!({"a": 1, "b": {"c": 2, "d": 3}, "e": 4});
        let known = json!({"a": 1, "b": {"c": 2}});
        assert_eq!(unknown_keys(&input, &known), vec!["b.d", "e"]);
    }
}
