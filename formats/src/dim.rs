//! The state dimensions cdsp handles: planar benchmarks (2), hand positions (3), joint configurations of arms
//! (up to 7) and poses (6). Fields are evaluated on the stack for n ≤ [`MAX_DIM`]; every file's `dim` is
//! checked with [`Dim`].

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The largest state dimension.
pub const MAX_DIM: usize = 8;

/// A state dimension cdsp handles: 2 to [`MAX_DIM`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "usize", into = "usize")]
pub struct Dim(usize);

/// A dimension cdsp does not handle; holds the number found.
#[derive(Debug, Error, PartialEq, Eq)]
#[error("dim is {0}, expected 2 to {MAX_DIM}")]
pub struct DimError(pub usize);

impl TryFrom<usize> for Dim {
    type Error = DimError;
    fn try_from(n: usize) -> Result<Self, DimError> {
        match n {
            2..=MAX_DIM => Ok(Dim(n)),
            _ => Err(DimError(n)),
        }
    }
}

impl From<Dim> for usize {
    fn from(d: Dim) -> usize {
        d.0
    }
}

impl Dim {
    /// The dimension as a number (2 to [`MAX_DIM`]).
    pub fn get(self) -> usize {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_to_eight_are_dimensions() {
        for n in 2..=8 {
            assert_eq!(Dim::try_from(n).map(usize::from), Ok(n));
        }
        for n in [0, 1, 9, 100] {
            assert_eq!(Dim::try_from(n), Err(DimError(n)));
        }
        assert_eq!(DimError(9).to_string(), "dim is 9, expected 2 to 8");
        assert!(serde_json::from_str::<Dim>("9").is_err());
        assert_eq!(
            serde_json::to_string(&Dim::try_from(3).unwrap()).unwrap(),
            "3"
        );
    }
}
