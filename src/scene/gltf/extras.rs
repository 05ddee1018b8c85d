//! radioray's own marks in glTF `extras`: `{"radioray": {"source": true}}` on a node or a
//! material makes its surfaces pass-1 source surfaces (`false`: never a source, even if
//! emissive), like `source` on a native object. Other extras are the file's business and
//! left alone; inside `radioray`, an unknown key is an error (with a suggestion), as in
//! the native format, so a typo does not silently do nothing.

use serde_json::Value;

use super::super::keys::did_you_mean;

const KEYS: &[&str] = &["source"];

/// The `source` mark of an `extras` value, if it has one; `whose` names the node or
/// material for messages.
pub fn source_mark(extras: &gltf::json::Extras, whose: &str) -> Result<Option<bool>, String> {
    let Some(raw) = extras else { return Ok(None) };
    let value: Value = serde_json::from_str(raw.get()).map_err(|e| format!("{whose}: extras are not JSON: {e}"))?;
    let Some(ours) = value.get("radioray") else { return Ok(None) };
    let Some(table) = ours.as_object() else {
        return Err(format!("{whose}: extras.radioray must be an object like {{\"source\": true}}"));
    };
    for key in table.keys() {
        if !KEYS.contains(&key.as_str()) {
            return Err(format!(
                "{whose}: unknown key '{key}' in extras.radioray{}; the keys are {}",
                did_you_mean(key, KEYS),
                KEYS.join(", ")
            ));
        }
    }
    match table.get("source") {
        None => Ok(None),
        Some(Value::Bool(b)) => Ok(Some(*b)),
        Some(other) => Err(format!("{whose}: extras.radioray.source must be true or false, not {other}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mark(json: &str) -> Result<Option<bool>, String> {
        let raw = serde_json::value::RawValue::from_string(json.to_string()).expect("valid JSON");
        source_mark(&Some(raw), "node 'n'")
    }

    #[test]
    fn marks() {
        assert_eq!(source_mark(&None, "x"), Ok(None));
        assert_eq!(mark(r#"{"other": 1}"#), Ok(None));
        assert_eq!(mark(r#"{"radioray": {"source": true}}"#), Ok(Some(true)));
        assert_eq!(mark(r#"{"radioray": {"source": false}}"#), Ok(Some(false)));
        assert!(mark(r#"{"radioray": {"sorce": true}}"#).unwrap_err().contains("did you mean 'source'"));
        assert!(mark(r#"{"radioray": {"source": 1}}"#).unwrap_err().contains("true or false"));
        assert!(mark(r#"{"radioray": true}"#).unwrap_err().contains("must be an object"));
    }
}
