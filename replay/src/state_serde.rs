//! How a padded state (`[f64; MAX_DIM]`) is stored in records (`#[serde(with = ...)]`): its numbers up to the last
//! non-zero one, but at least three — exactly the three numbers every record held before states grew beyond 3-D,
//! so Cartesian records keep their bytes and older files still read. Reading pads with zeros.

use model::field::MAX_DIM;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// Numbers always written: a 2-D or 3-D state is written as three.
const AT_LEAST: usize = 3;

fn stored(p: &[f64; MAX_DIM]) -> &[f64] {
    let used = p.iter().rposition(|&x| x != 0.0).map_or(0, |i| i + 1);
    &p[..used.max(AT_LEAST)]
}

fn padded<E: serde::de::Error>(v: Vec<f64>) -> Result<[f64; MAX_DIM], E> {
    if v.len() > MAX_DIM {
        return Err(E::custom(format!(
            "a state of {} numbers; at most {MAX_DIM}",
            v.len()
        )));
    }
    let mut p = [0.0; MAX_DIM];
    p[..v.len()].copy_from_slice(&v);
    Ok(p)
}

/// `#[serde(with = "crate::state_serde")]` on a `[f64; MAX_DIM]`.
pub fn serialize<S: Serializer>(p: &[f64; MAX_DIM], s: S) -> Result<S::Ok, S::Error> {
    stored(p).serialize(s)
}

/// See [`serialize`].
pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; MAX_DIM], D::Error> {
    padded(Vec::deserialize(d)?)
}

/// `#[serde(with = "crate::state_serde::option")]` on an `Option<[f64; MAX_DIM]>`.
pub mod option {
    use super::*;

    /// Serializes the state, if any.
    pub fn serialize<S: Serializer>(p: &Option<[f64; MAX_DIM]>, s: S) -> Result<S::Ok, S::Error> {
        p.as_ref().map(stored).serialize(s)
    }

    /// See [`serialize`].
    pub fn deserialize<'de, D: Deserializer<'de>>(
        d: D,
    ) -> Result<Option<[f64; MAX_DIM]>, D::Error> {
        Option::<Vec<f64>>::deserialize(d)?.map(padded).transpose()
    }
}

/// `#[serde(with = "crate::state_serde::list")]` on a `Vec<[f64; MAX_DIM]>`.
pub mod list {
    use super::*;

    /// Serializes every state.
    pub fn serialize<S: Serializer>(ps: &[[f64; MAX_DIM]], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(ps.iter().map(stored))
    }

    /// See [`serialize`].
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<[f64; MAX_DIM]>, D::Error> {
        Vec::<Vec<f64>>::deserialize(d)?
            .into_iter()
            .map(padded::<D::Error>)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    #[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
    struct S {
        #[serde(with = "super")]
        p: [f64; super::MAX_DIM],
        #[serde(with = "super::option")]
        o: Option<[f64; super::MAX_DIM]>,
        #[serde(with = "super::list")]
        l: Vec<[f64; super::MAX_DIM]>,
    }

    #[test]
    fn planar_and_3d_states_are_three_numbers_and_longer_ones_keep_theirs() {
        let mut seven = [0.0; super::MAX_DIM];
        seven[..7].copy_from_slice(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
        let mut planar = [0.0; super::MAX_DIM];
        planar[..2].copy_from_slice(&[0.5, -0.25]);
        let s = S {
            p: planar,
            o: Some(seven),
            l: vec![planar, [0.0; super::MAX_DIM]],
        };
        let text = serde_json::to_string(&s).unwrap();
        assert_eq!(
            text,
            r#"{"p":[0.5,-0.25,0.0],"o":[1.0,2.0,3.0,4.0,5.0,6.0,7.0],"l":[[0.5,-0.25,0.0],[0.0,0.0,0.0]]}"#
        );
        assert_eq!(serde_json::from_str::<S>(&text).unwrap(), s);
        assert!(serde_json::from_str::<S>(r#"{"p":[1,2,3,4,5,6,7,8,9],"o":null,"l":[]}"#).is_err());
    }
}
