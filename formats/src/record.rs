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

/// The typed record of a metadata map. Every value must be JSON text; the error names the key that is not.
pub fn from_map<T: DeserializeOwned>(
    map: &BTreeMap<String, String>,
) -> Result<T, serde_json::Error> {
    from_map_with_raw(map, &[])
}

/// [`from_map`] for a record some of whose keys older files wrote as raw text instead of JSON text: a value
/// of one of `raw_keys` that is not JSON text is read as a string (cdsp-learn before model format 3 wrote
/// `tool_version` and `demos_sha256` so). Any other key must be JSON text.
pub fn from_map_with_raw<T: DeserializeOwned>(
    map: &BTreeMap<String, String>,
    raw_keys: &[&str],
) -> Result<T, serde_json::Error> {
    let object = map
        .iter()
        .map(|(k, v)| match serde_json::from_str(v) {
            Ok(value) => Ok((k.clone(), value)),
            Err(_) if raw_keys.contains(&k.as_str()) => Ok((k.clone(), v.clone().into())),
            Err(e) => Err(serde::de::Error::custom(format!(
                "{k} is not JSON text: {e}"
            ))),
        })
        .collect::<Result<serde_json::Map<_, _>, serde_json::Error>>()?;
    serde_json::from_value(serde_json::Value::Object(object))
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
    fn raw_text_reads_as_a_string_only_under_the_keys_given() {
        let map = BTreeMap::from([
            ("name".to_string(), "0.1.0".to_string()),
            ("values".to_string(), "[1.5]".to_string()),
            ("maybe".to_string(), "7".to_string()),
        ]);
        let r: R = from_map_with_raw(&map, &["name"]).unwrap();
        assert_eq!(r.name, "0.1.0");
        assert_eq!(r.maybe, Some(7));
        let err = from_map::<R>(&map).unwrap_err().to_string();
        assert!(err.contains("name is not JSON text"), "{err}");
        let mut raw_values = map.clone();
        raw_values.insert("values".into(), "1.5, 2".into());
        let err = from_map_with_raw::<R>(&raw_values, &["name"]).unwrap_err();
        assert!(err.to_string().contains("values is not JSON text"), "{err}");
    }

    #[test]
    fn a_record_that_is_not_an_object_is_an_error() {
        let err = to_map(&[1, 2]).unwrap_err();
        assert!(err.to_string().contains("not an array"), "{err}");
    }
}
