//! Yoshikawa's manipulability measure and its analytic gradient.

use nalgebra::{Cholesky, Matrix6, U6};

use super::{Hessian, Jacobian, JointVector};

/// Relative size of the smallest Cholesky pivot below which the gradient is computed from the
/// singular value decomposition instead (the Cholesky path loses accuracy near singularities).
const CHOLESKY_PIVOT_RATIO: f64 = 1e-6;

/// `w = sqrt(det(J Jᵀ))` (length³ for the paper's chain; `|det J|` when J is square).
///
/// `w = 0` exactly when `rank J < 6`; for chains with fewer than six joints it is always 0.
pub fn manipulability(j: &Jacobian) -> f64 {
    match well_conditioned_cholesky(j) {
        Some(chol) => chol.l_dirty().diagonal().product(),
        None => j.svd(false, false).singular_values.product(),
    }
}

/// The Cholesky factor of `J Jᵀ`, unless it fails or its pivots spread by more than
/// `1 / CHOLESKY_PIVOT_RATIO`.
fn well_conditioned_cholesky(j: &Jacobian) -> Option<Cholesky<f64, U6>> {
    let gram: Matrix6<f64> = j * j.transpose();
    let chol = gram.cholesky()?;
    let pivots = chol.l_dirty().diagonal();
    (pivots.min() > CHOLESKY_PIVOT_RATIO * pivots.max()).then_some(chol)
}

/// `w` and `∂w/∂q` (length³/rad per entry, padded), from the Jacobian and its Hessian.
///
/// Uses `∂w/∂q_i = w · tr(Jᵀ (J Jᵀ)⁻¹ ∂J/∂q_i)`, evaluated with a Cholesky factorisation. Near a
/// singularity, where that loses accuracy, it switches to the equivalent
/// `∂w/∂q_i = Σ_k (Π_{l≠k} σ_l) u_kᵀ (∂J/∂q_i) v_k`, which stays finite at `w = 0` (there it is the
/// derivative along the branch of the smallest singular value the SVD happened to pick).
pub fn manipulability_and_gradient(j: &Jacobian, h: &Hessian) -> (f64, JointVector) {
    let n = h.dof();
    let mut gradient = JointVector::zeros();
    if let Some(chol) = well_conditioned_cholesky(j) {
        let w = chol.l_dirty().diagonal().product();
        let weights = chol.solve(j);
        for (i, g) in gradient.iter_mut().enumerate().take(n) {
            *g = w * weights.dot(h.slice(i));
        }
        return (w, gradient);
    }
    let svd = j.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        unreachable!("SVD was asked for both U and Vᵀ");
    };
    let sigma = svd.singular_values;
    let w = sigma.product();
    for k in 0..6 {
        let others: f64 = (0..6).filter(|&l| l != k).map(|l| sigma[l]).product();
        if others == 0.0 {
            continue;
        }
        let u_k = u.column(k);
        let v_k = v_t.row(k).transpose();
        for (i, g) in gradient.iter_mut().enumerate().take(n) {
            *g += others * u_k.dot(&(h.slice(i) * v_k));
        }
    }
    (w, gradient)
}
