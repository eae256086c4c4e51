//! The metadata records of cdsp's files (`cdsp.ingest`, `cdsp.learn`, `cdsp.replay`): a typed record is
//! stored as an MCAP metadata map with one key per field and every value JSON text (`docs/contract.md`).
//! This module is the one way records go to and from such maps.

use serde::de::DeserializeOwned;
use serde::Serialize;
use std::collections::BTreeMap;

/// The metadata map of `record`: each top-level field under its own key, its value as JSON text.
pub fn to_map<T: Serialize>(record: &T) -> Result<BTreeMap<String, String>, serde_json::Error> {
    match serde_json::to_value(record)? {
        serde_json::Value::Object(object) => Ok(object
            .into_iter()
            .map(|(k, v)| (k, v.to_string()))
            .collect()),
        other => Err(serde::ser::Error::custom(format!(
            "a record must serialise to a JSON object, not {}",
            kind(&other)
        ))),
    }
}

/// The JSON object of a metadata map. Values that are not JSON text are taken as strings: cdsp-learn
/// before model format 3 wrote `tool_version` and `demos_sha256` raw.
pub fn to_object(map: &BTreeMap<String, String>) -> serde_json::Map<String, serde_json::Value> {
    map.iter()
        .map(|(k, v)| {
            let value = serde_json::from_str(v).unwrap_or_else(|_| v.clone().into());
            (k.clone(), value)
        })
        .collect()
}

/// The typed record of a metadata map (see [`to_object`] for values written raw).
pub fn from_map<T: DeserializeOwned>(
    map: &BTreeMap<String, String>,
) -> Result<T, serde_json::Error> {
    serde_json::from_value(serde_json::Value::Object(to_object(map)))
}

fn kind(v: &serde_json::Value) -> &'static str {
    match v {
        serde_json::Value::Null => "null",
        serde_json::Value::Bool(_) => "a boolean",
        serde_json::Value::Number(_) => "a number",
        serde_json::Value::String(_) => "a string",
        serde_json::Value::Array(_) => "an array",
        serde_json::Value::Object(_) => "an object",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct R {
        name: String,
        values: Vec<f64>,
        maybe: Option<u32>,
    }

    #[test]
    fn every_value_is_json_text_and_reads_back() {
        let r = R {
            name: "0.1.0".into(),
            values: vec![0.1, 1e-300],
            maybe: None,
        };
        let map = to_map(&r).unwrap();
        for v in map.values() {
            serde_json::from_str::<serde_json::Value>(v).unwrap();
        }
        assert_eq!(map["name"], "\"0.1.0\"");
        assert_eq!(from_map::<R>(&map).unwrap(), r);
    }

    #[test]
    fn raw_legacy_strings_read_as_strings() {
        let map = BTreeMap::from([
            ("name".to_string(), "0.1.0".to_string()),
            ("values".to_string(), "[1.5]".to_string()),
            ("maybe".to_string(), "7".to_string()),
        ]);
        let r: R = from_map(&map).unwrap();
        assert_eq!(r.name, "0.1.0");
        assert_eq!(r.maybe, Some(7));
    }

    #[test]
    fn a_record_that_is_not_an_object_is_an_error() {
        let err = to_map(&[1, 2]).unwrap_err();
        assert!(err.to_string().contains("not an array"), "{err}");
    }
}
