//! Every coefficient on its own: the paper's reading of "the statistics of coefficients"
//! (Sec. 2; its Fig. 1 draws uniform coefficients). Correlations between coefficients are lost.

use super::{Marginal, MarginalKind};
use crate::stats::rng::Stream;
use serde::{Deserialize, Serialize};

/// Every coefficient drawn on its own from its marginal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IndependentModel {
    /// Kind of marginal fitted.
    pub marginal: MarginalKind,
    /// One marginal per coefficient, in vector layout.
    pub coefficients: Vec<Marginal>,
}

impl IndependentModel {
    /// Fit one marginal of kind `marginal` to each column of `x`.
    pub fn fit(x: &[Vec<f64>], marginal: MarginalKind) -> Self {
        let p = x[0].len();
        let coefficients = (0..p)
            .map(|j| {
                let col: Vec<f64> = x.iter().map(|r| r[j]).collect();
                Marginal::fit(marginal, &col)
            })
            .collect();
        IndependentModel {
            marginal,
            coefficients,
        }
    }

    /// Consistency of a model read from a file.
    pub fn validate(&self) -> Result<(), String> {
        for (j, m) in self.coefficients.iter().enumerate() {
            m.check().map_err(|e| format!("coefficient {j}: {e}"))?;
        }
        Ok(())
    }

    /// One draw: a coefficient vector.
    pub fn draw(&self, s: &mut Stream) -> Vec<f64> {
        self.coefficients.iter().map(|m| m.draw(s)).collect()
    }
}
