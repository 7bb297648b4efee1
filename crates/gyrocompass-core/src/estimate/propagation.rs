//! From the Earth-rate vector g = k·Ω in the table frame to azimuth and latitude, with
//! first-order error propagation (docs/method.md §6):
//! A = atan2(−g_y, g_x), φ = atan2(g_z, √(g_x² + g_y²)), k = |g| / Ω.

use crate::math;

/// Azimuth in [0, 2π) from the horizontal components of g.
pub fn azimuth_rad(g: &[f64; 3]) -> f64 {
    math::wrap_two_pi(math::atan2(-g[1], g[0]))
}

/// Latitude in [−π/2, π/2] from g.
pub fn latitude_rad(g: &[f64; 3]) -> f64 {
    math::atan2(g[2], math::hypot(g[0], g[1]))
}

/// Gradient of the azimuth with respect to (g_x, g_y, g_z).
pub fn azimuth_gradient(g: &[f64; 3]) -> [f64; 3] {
    let r2 = g[0] * g[0] + g[1] * g[1];
    [g[1] / r2, -g[0] / r2, 0.0]
}

/// Gradient of the latitude with respect to (g_x, g_y, g_z).
pub fn latitude_gradient(g: &[f64; 3]) -> [f64; 3] {
    let r = math::hypot(g[0], g[1]);
    let n2 = r * r + g[2] * g[2];
    [-g[2] * g[0] / (r * n2), -g[2] * g[1] / (r * n2), r / n2]
}

/// Gradient of |g| with respect to (g_x, g_y, g_z).
pub fn norm_gradient(g: &[f64; 3]) -> [f64; 3] {
    let n = math::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
    [g[0] / n, g[1] / n, g[2] / n]
}

/// The variance Jᵀ C J of a scalar function with gradient `j` and 3×3 covariance `c`.
pub fn quadratic_form(j: &[f64; 3], c: &[[f64; 3]; 3]) -> f64 {
    let mut v = 0.0;
    for a in 0..3 {
        for b in 0..3 {
            v += j[a] * c[a][b] * j[b];
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradients_match_finite_differences() {
        let g = [3.0, -1.5, 2.0];
        let h = 1e-6;
        for (f, grad) in [
            (azimuth_rad as fn(&[f64; 3]) -> f64, azimuth_gradient(&g)),
            (latitude_rad, latitude_gradient(&g)),
        ] {
            for i in 0..3 {
                let mut gp = g;
                let mut gm = g;
                gp[i] += h;
                gm[i] -= h;
                let fd = (f(&gp) - f(&gm)) / (2.0 * h);
                assert!(
                    (fd - grad[i]).abs() < 1e-8,
                    "component {i}: {fd} vs {}",
                    grad[i]
                );
            }
        }
    }
}
