//! The Gaussian proposals of the gradient-informed small steps, in the replay's variables:
//! H2MC's anisotropic Gaussian from g and H (Li et al. 2015, section 4) and the
//! Metropolis-adjusted Langevin proposal from g (Roberts and Tweedie 1996; Luan et al.
//! 2020), each with its log density, which both directions of the acceptance ratio read.

/// N(mean, P^-1) with P = E diag(prec) E^T: E's columns (row-major m x m, `e[i * m + k]`
/// the i-th component of eigenvector k) orthonormal.
#[derive(Clone, Debug, Default)]
pub struct Gaussian {
    pub m: usize,
    pub mean: Vec<f64>,
    pub e: Vec<f64>,
    pub prec: Vec<f64>,
    /// H2MC: the Hessian was too flat to shape the step (dpt's test ||H||_F < 0.5 /
    /// sigma^2) and the isotropic prior alone was used.
    pub isotropic: bool,
    /// H's eigenvalues and the offsets along its eigenvectors (buffers kept between steps).
    lambda: Vec<f64>,
    offset: Vec<f64>,
}

/// H2MC's parameters: the prior's standard deviation sigma (in primary-sample units) and
/// the Hamiltonian time L (in units of each eigen-direction's own period, as dpt).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct H2mcParams {
    pub sigma: f64,
    pub l: f64,
}

impl Gaussian {
    fn reset(&mut self, m: usize) {
        self.m = m;
        self.mean.clear();
        self.mean.resize(m, 0.0);
        self.e.clear();
        self.e.resize(m * m, 0.0);
        for i in 0..m {
            self.e[i * m + i] = 1.0;
        }
        self.prec.clear();
        self.isotropic = false;
    }

    /// H2MC (Li et al. 2015, eqs. 9-12): in each eigen-direction e_k of H (eigenvalue
    /// lambda_k, gradient component g_k = e_k . g), the second-order Taylor model of log f
    /// moved by Hamiltonian dynamics with momentum N(0, 1) for the time L / sqrt|lambda_k|
    /// ends at a Gaussian of mean g_k / |lambda_k| (1 - cos L) and variance sin^2 L /
    /// |lambda_k| where log f curves down (lambda_k < 0), (cosh L - 1) and sinh^2 L where
    /// it curves up, and L^2 g_k / 2 and L^2 where it is flat (|lambda_k| <= 1e-10); that
    /// Gaussian times the isotropic prior N(0, sigma^2) is the proposal of the offset. A
    /// Hessian with ||H||_F < 0.5 / sigma^2 gives the prior alone (`isotropic`).
    pub fn h2mc(&mut self, g: &[f64], h: &[f64], p: H2mcParams, scratch: &mut Vec<f64>) {
        let m = g.len();
        self.reset(m);
        let inv_s2 = 1.0 / (p.sigma * p.sigma);
        let norm = h.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm < 0.5 * inv_s2 || g.iter().chain(h).any(|x| !x.is_finite()) {
            self.prec.resize(m, inv_s2);
            self.isotropic = true;
            return;
        }
        scratch.clear();
        scratch.extend_from_slice(h);
        self.lambda.clear();
        self.lambda.resize(m, 0.0);
        self.offset.clear();
        self.offset.resize(m, 0.0);
        jacobi_eigen(scratch, m, &mut self.e, &mut self.lambda);
        let (sin2, cos1) = (p.l.sin().powi(2), 1.0 - p.l.cos());
        let (sinh2, cosh1) = (p.l.sinh().powi(2), p.l.cosh() - 1.0);
        for k in 0..m {
            let gk: f64 = (0..m).map(|i| self.e[i * m + k] * g[i]).sum();
            let a = self.lambda[k].abs();
            let (var, o) = if a > 1e-10 {
                if self.lambda[k] > 0.0 {
                    (sinh2 / a, gk / a * cosh1)
                } else {
                    (sin2 / a, gk / a * cos1)
                }
            } else {
                (p.l * p.l, 0.5 * gk * p.l * p.l)
            };
            let q = if var > 1e-10 { 1.0 / var } else { 0.0 };
            let post = q + inv_s2;
            self.prec.push(post);
            self.offset[k] = o * q / post;
        }
        for i in 0..m {
            self.mean[i] = (0..m).map(|k| self.e[i * m + k] * self.offset[k]).sum();
        }
    }

    /// MALA: N(tau^2 / 2 g, tau^2 I), a fixed isotropic preconditioner.
    pub fn langevin(&mut self, g: &[f64], tau: f64) {
        let m = g.len();
        self.reset(m);
        for (mi, gi) in self.mean.iter_mut().zip(g) {
            *mi = 0.5 * tau * tau * gi;
        }
        self.prec.resize(m, 1.0 / (tau * tau));
        self.isotropic = g.iter().any(|x| !x.is_finite());
        if self.isotropic {
            self.mean.iter_mut().for_each(|x| *x = 0.0);
        }
    }

    /// An offset drawn from the Gaussian, from standard normals `z`: mean + E diag(prec^-1/2) z.
    pub fn sample(&self, z: &[f64], out: &mut Vec<f64>) {
        let m = self.m;
        out.clear();
        for i in 0..m {
            let s: f64 = (0..m)
                .map(|k| self.e[i * m + k] * z[k] / self.prec[k].sqrt())
                .sum();
            out.push(self.mean[i] + s);
        }
    }

    /// log N(d; mean, P^-1).
    pub fn log_pdf(&self, d: &[f64]) -> f64 {
        let m = self.m;
        let mut q = 0.0;
        let mut log_det = 0.0;
        for k in 0..m {
            let z: f64 = (0..m)
                .map(|i| self.e[i * m + k] * (d[i] - self.mean[i]))
                .sum();
            q += self.prec[k] * z * z;
            log_det += self.prec[k].ln();
        }
        -0.5 * m as f64 * (2.0 * std::f64::consts::PI).ln() + 0.5 * log_det - 0.5 * q
    }
}

/// Eigen-decomposition of the symmetric m x m matrix `a` (row-major, destroyed) by cyclic
/// Jacobi rotations (Golub and Van Loan, section 8.5): eigenvectors into the columns of
/// `v` (row-major), eigenvalues into `lambda`. Converges quadratically; 30 sweeps bound it.
pub fn jacobi_eigen(a: &mut [f64], m: usize, v: &mut [f64], lambda: &mut [f64]) {
    for i in 0..m {
        for j in 0..m {
            v[i * m + j] = if i == j { 1.0 } else { 0.0 };
        }
    }
    for _ in 0..30 {
        let off: f64 = (0..m)
            .flat_map(|i| (0..m).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i * m + j] * a[i * m + j])
            .sum();
        let diag: f64 = (0..m).map(|i| a[i * m + i] * a[i * m + i]).sum();
        if off <= 1e-30 * diag.max(1e-300) {
            break;
        }
        for p in 0..m {
            for q in p + 1..m {
                let apq = a[p * m + q];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[q * m + q] - a[p * m + p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..m {
                    let (akp, akq) = (a[k * m + p], a[k * m + q]);
                    a[k * m + p] = c * akp - s * akq;
                    a[k * m + q] = s * akp + c * akq;
                }
                for k in 0..m {
                    let (apk, aqk) = (a[p * m + k], a[q * m + k]);
                    a[p * m + k] = c * apk - s * aqk;
                    a[q * m + k] = s * apk + c * aqk;
                }
                for k in 0..m {
                    let (vkp, vkq) = (v[k * m + p], v[k * m + q]);
                    v[k * m + p] = c * vkp - s * vkq;
                    v[k * m + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    for i in 0..m {
        lambda[i] = a[i * m + i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A V diag(lambda) V^T = A for a random symmetric matrix, V orthonormal.
    #[test]
    fn jacobi_decomposes() {
        let m = 7;
        let mut a = vec![0.0; m * m];
        let mut x = 0.37f64;
        for i in 0..m {
            for j in i..m {
                x = (x * 9301.0 + 0.4927).fract();
                a[i * m + j] = x - 0.5;
                a[j * m + i] = x - 0.5;
            }
        }
        let orig = a.clone();
        let (mut v, mut l) = (vec![0.0; m * m], vec![0.0; m]);
        jacobi_eigen(&mut a, m, &mut v, &mut l);
        for i in 0..m {
            for j in 0..m {
                let r: f64 = (0..m).map(|k| v[i * m + k] * l[k] * v[j * m + k]).sum();
                assert!(
                    (r - orig[i * m + j]).abs() < 1e-12,
                    "{r} {}",
                    orig[i * m + j]
                );
                let o: f64 = (0..m).map(|k| v[k * m + i] * v[k * m + j]).sum();
                assert!((o - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
    }

    /// On a Gaussian target log f = -x^T A x / 2 (A positive definite), H2MC with L = pi/2
    /// and a wide prior proposes close to the target itself (mean at the mode, covariance
    /// A^-1), whatever the state: the Hamiltonian flow of a quadratic for a quarter period.
    #[test]
    fn h2mc_of_a_gaussian_is_the_gaussian() {
        let a = [4.0, 1.0, 1.0, 2.0];
        let x = [0.3, -0.2];
        let g = [-(a[0] * x[0] + a[1] * x[1]), -(a[2] * x[0] + a[3] * x[1])];
        let h = [-a[0], -a[1], -a[2], -a[3]];
        let mut q = Gaussian::default();
        let p = H2mcParams {
            sigma: 1e4,
            l: std::f64::consts::FRAC_PI_2,
        };
        q.h2mc(&g, &h, p, &mut Vec::new());
        assert!(!q.isotropic);
        assert!(
            (q.mean[0] + x[0]).abs() < 1e-6 && (q.mean[1] + x[1]).abs() < 1e-6,
            "{:?}",
            q.mean
        );
        // The density at the offset that lands on the mode is the target's peak density.
        let det: f64 = a[0] * a[3] - a[1] * a[2];
        let peak = -(2.0 * std::f64::consts::PI).ln() + 0.5 * det.ln();
        assert!((q.log_pdf(&[-x[0], -x[1]]) - peak).abs() < 1e-6);
    }

    /// The proposal is where Hamiltonian dynamics on the quadratic model of log f ends (Li
    /// et al. 2015, section 4.2): for H with one eigenvalue of each sign (rotated off the
    /// axes) and a prior too wide to matter, the mean is the endpoint of the flow from
    /// momentum 0 and the standard deviation along each eigenvector the endpoint's
    /// displacement per unit initial momentum, integrated by leapfrog for time L / sqrt|lambda|
    /// in that direction. (Break: sinh and cosh - 1 replaced by sin and 1 - cos, the sign
    /// handling dropped: the upward direction's mean is off by 1.5x.)
    #[test]
    fn h2mc_is_the_hamiltonian_flow_of_the_quadratic_model() {
        let (l1, l2, th) = (-30.0f64, 12.0f64, 0.4f64);
        let (c, s) = (th.cos(), th.sin());
        let e = [[c, -s], [s, c]];
        let h = [
            l1 * c * c + l2 * s * s,
            (l1 - l2) * c * s,
            (l1 - l2) * c * s,
            l1 * s * s + l2 * c * c,
        ];
        let g = [0.7, -1.3];
        let l = std::f64::consts::FRAC_PI_2;
        let mut q = Gaussian::default();
        q.h2mc(&g, &h, H2mcParams { sigma: 1e6, l }, &mut Vec::new());
        for (k, &lk) in [l1, l2].iter().enumerate() {
            let ek = [e[0][k], e[1][k]];
            let gk = ek[0] * g[0] + ek[1] * g[1];
            // Along e_k the model is gk x + lk x^2 / 2: x'' = gk + lk x.
            let flow = |p0: f64| {
                let t = l / lk.abs().sqrt();
                let n = 200_000;
                let dt = t / n as f64;
                let (mut x, mut p) = (0.0f64, p0);
                for _ in 0..n {
                    p += 0.5 * dt * (gk + lk * x);
                    x += dt * p;
                    p += 0.5 * dt * (gk + lk * x);
                }
                x
            };
            let (mean, spread) = (flow(0.0), flow(1.0) - flow(0.0));
            let qm = q.mean[0] * ek[0] + q.mean[1] * ek[1];
            // The Gaussian's eigenvectors are H's up to order and sign: find e_k's precision.
            let j = (0..2)
                .max_by(|&a, &b| {
                    let d = |j: usize| (q.e[j] * ek[0] + q.e[2 + j] * ek[1]).abs();
                    d(a).total_cmp(&d(b))
                })
                .unwrap();
            let sd = 1.0 / q.prec[j].sqrt();
            assert!(
                (qm - mean).abs() < 1e-6 * mean.abs().max(1.0),
                "mean {qm} against the flow's {mean} (lambda {lk})"
            );
            assert!(
                (sd - spread.abs()).abs() < 1e-6 * sd,
                "sd {sd} against the flow's {spread} (lambda {lk})"
            );
        }
    }
}
