//! The shape of the object points: centroid, principal axes and spreads, with the tests for
//! coincident and collinear points.
//!
//! The tests are relative, so a point set and the same set in other units (scaled by 1e-200 or
//! 1e200) get the same verdict: the spread is compared with the coordinates' own size (what
//! rounding can resolve), never with an absolute unit. The scatter matrix is formed from the
//! centred coordinates divided by their spread, so its entries are at most `N` whatever the
//! units, and squares can neither overflow nor underflow.

use nalgebra::{Matrix3, Vector3};

use super::PnpError;
use super::linalg::{ascending_order, symmetric_eigen};

/// Points whose spread (largest centred coordinate) is at most this fraction of their largest
/// coordinate are coincident: their differences are at the level of the coordinates' rounding.
pub(super) const COINCIDENT_REL: f64 = 1e-9;

/// `σ2/σ1` at most this: the points lie on a line.
pub(super) const COLLINEAR_REL: f64 = 1e-6;

/// Centroid, principal axes and singular values of the centred object points.
pub(super) struct PointShape {
    /// Mean of the points.
    pub centroid: Vector3<f64>,
    /// Rows: principal directions, largest spread first, forming a proper rotation.
    pub axes: Matrix3<f64>,
    /// Singular values of the centred N×3 coordinate matrix, descending.
    pub sigma: [f64; 3],
}

impl PointShape {
    /// Analyses finite points (at least one).
    ///
    /// # Errors
    /// [`PnpError::Degenerate`] when the points coincide or are collinear.
    pub fn analyse(object: &[Vector3<f64>]) -> Result<Self, PnpError> {
        let n = object.len() as f64;
        let centroid = object.iter().sum::<Vector3<f64>>() / n;
        let size = object.iter().fold(0.0_f64, |m, p| m.max(p.amax()));
        let spread = object
            .iter()
            .fold(0.0_f64, |m, p| m.max((p - centroid).amax()));
        if spread <= COINCIDENT_REL * size {
            return Err(PnpError::Degenerate(format!(
                "all object points coincide (they spread over {spread:e} at coordinates of size \
                 {size:e}, below the {COINCIDENT_REL:e} relative resolution); give at least 4 \
                 distinct points"
            )));
        }
        let scatter = object.iter().fold(Matrix3::zeros(), |m, p| {
            let d = (p - centroid) / spread;
            m + d * d.transpose()
        });
        let (values, vectors) = symmetric_eigen(&scatter).ok_or(PnpError::Singular(
            "the principal axes of the object points",
        ))?;
        let mut order: [usize; 3] = ascending_order(values.as_slice());
        order.reverse();
        let sigma = order.map(|i| values[i].max(0.0).sqrt() * spread);
        if sigma[1] <= COLLINEAR_REL * sigma[0] {
            return Err(PnpError::Degenerate(
                "the object points are collinear; a line does not fix the rotation about it"
                    .to_owned(),
            ));
        }
        let mut axes = Matrix3::zeros();
        for (row, &i) in order.iter().enumerate() {
            axes.set_row(row, &vectors.column(i).transpose());
        }
        if axes.determinant() < 0.0 {
            axes.row_mut(2).neg_mut();
        }
        Ok(Self {
            centroid,
            axes,
            sigma,
        })
    }

    /// `σ3/σ2`: how far the points are from their best-fit plane, relative to their in-plane
    /// extent (0 for coplanar points).
    pub fn flatness(&self) -> f64 {
        self.sigma[2] / self.sigma[1]
    }
}
