//! `autodiff::Dual2` against closed forms and central finite differences of the same
//! generic code evaluated in f64. The bound comes from the step: the truncation error of
//! D(h) estimated by (D(2h) - D(h)) / 3, as the error is O(h^2), plus the roundoff 2 s / 2h
//! for first and 4 s / 4h^2 for second differences, with s the evaluation's own rounding
//! noise measured at the point (symmetric second differences at steps of 1e-9, where the
//! function's curvature adds under 1e-17: what is left is rounding; a lobe near its peak
//! loses digits to cancellation that eps |f| does not see).

use mlt::autodiff::{Dual2, Packed, Real, Tri, V3};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Every elementary function at once, in a well-conditioned domain (x in [0.2, 0.8]^3).
fn every_function<T: Real>(x: [T; 3]) -> T {
    let [a, b, c] = x;
    let s = (a * a + b * b + c).sqrt();
    let t = (a * b).exp() / (c + T::c(1.0)) + (b + T::c(0.5)).ln() * (a * c).sin();
    let u = (b - c).cos() * (a * T::c(0.7)).tan() + (a - T::c(0.1)).acos() * (c * T::c(0.9)).asin();
    let v = (b - T::c(0.45)).atan2(a - c + T::c(0.7)) * s.recip() + (c + b).powf(2.5);
    let w = (a - b).abs() + a.max(c) * b.min(c) - c.sqr();
    s * t + u - v / (a + T::c(0.3)) + w
}

/// The log of the GGX distribution of the half vector between two directions given by
/// spherical angles (the shape of a glossy lobe in its samples, as the H2MC replay will see
/// it), plus |wi x wo|^2 so that every V3 operation is differentiated.
fn ggx_of_angles<T: Real>(x: [T; 4]) -> T {
    let dir = |theta: T, phi: T| {
        V3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        )
    };
    let (wi, wo) = (dir(x[0], x[1]), dir(x[2], x[3]));
    let h = (wi + wo).normalize();
    let alpha2 = T::c(0.2 * 0.2);
    let cos2 = h.z * h.z;
    let d = cos2 * (alpha2 - T::c(1.0)) + T::c(1.0);
    (alpha2 / (T::c(std::f64::consts::PI) * d * d)).ln() + wi.cross(wo).length_squared()
}

/// Away from the kinks of abs, max and min (every pair of inputs 0.02 apart: the largest
/// difference stencil reaches 4e-3 along each of two inputs).
fn smooth_at(x: &[f64]) -> bool {
    x.iter()
        .enumerate()
        .all(|(i, a)| x[i + 1..].iter().all(|b| (a - b).abs() > 0.02))
}

fn at<const N: usize>(x: [f64; N], moves: &[(usize, f64)]) -> [f64; N] {
    let mut y = x;
    for &(i, d) in moves {
        y[i] += d;
    }
    y
}

fn gradient_fd<const N: usize>(f: &dyn Fn([f64; N]) -> f64, x: [f64; N], i: usize, h: f64) -> f64 {
    (f(at(x, &[(i, h)])) - f(at(x, &[(i, -h)]))) / (2.0 * h)
}

fn hessian_fd<const N: usize>(
    f: &dyn Fn([f64; N]) -> f64,
    x: [f64; N],
    i: usize,
    j: usize,
    h: f64,
) -> f64 {
    let p = |si: f64, sj: f64| f(at(x, &[(i, si * h), (j, sj * h)]));
    (p(1.0, 1.0) - p(1.0, -1.0) - p(-1.0, 1.0) + p(-1.0, -1.0)) / (4.0 * h * h)
}

/// The rounding noise of f at x: the largest |f(x + d) + f(x - d) - 2 f(x)| / 2 over
/// small random steps d.
fn rounding_noise<const N: usize>(
    f: &dyn Fn([f64; N]) -> f64,
    x: [f64; N],
    rng: &mut Xoshiro256PlusPlus,
) -> f64 {
    let fx = f(x);
    let mut s = f64::EPSILON * fx.abs();
    for k in 1..=8 {
        let d: [f64; N] = std::array::from_fn(|_| k as f64 * 1e-9 * (rng.random::<f64>() - 0.5));
        let plus = f(std::array::from_fn(|i| x[i] + d[i]));
        let minus = f(std::array::from_fn(|i| x[i] - d[i]));
        s = s.max((plus + minus - 2.0 * fx).abs() / 2.0);
    }
    s
}

/// The worst |analytic - fd| / bound over random points; each must be <= 1.
fn check<const N: usize>(
    f64_f: &dyn Fn([f64; N]) -> f64,
    dual_f: &dyn Fn([Dual2<N>; N]) -> Dual2<N>,
    lo: f64,
    hi: f64,
    seed: u64,
) -> (f64, f64)
where
    Tri<N>: Packed,
{
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let (mut worst_g, mut worst_h) = (0.0f64, 0.0f64);
    for _ in 0..200 {
        let x: [f64; N] = std::array::from_fn(|_| lo + (hi - lo) * rng.random::<f64>());
        if !smooth_at(&x) {
            continue;
        }
        let d = dual_f(Dual2::variables(x));
        let fx = f64_f(x);
        assert!(
            (d.v - fx).abs() <= 1e-14 * fx.abs().max(1.0),
            "value {} against {}",
            d.v,
            fx
        );
        let noise = rounding_noise(f64_f, x, &mut rng);
        for i in 0..N {
            let (h1, h2) = (1e-4, 2e-4);
            let (d1, d2) = (gradient_fd(f64_f, x, i, h1), gradient_fd(f64_f, x, i, h2));
            let bound = 4.0 * ((d2 - d1).abs() / 3.0 + noise / h1) + 1e-12;
            worst_g = worst_g.max((d.g[i] - d1).abs() / bound);
            for j in 0..N {
                let (k1, k2) = (1e-3, 2e-3);
                let (e1, e2) = (
                    hessian_fd(f64_f, x, i, j, k1),
                    hessian_fd(f64_f, x, i, j, k2),
                );
                let bound = 4.0 * ((e2 - e1).abs() / 3.0 + noise / (k1 * k1)) + 1e-10;
                worst_h = worst_h.max((d.hess(i, j) - e1).abs() / bound);
            }
        }
    }
    (worst_g, worst_h)
}

#[test]
fn closed_forms_are_exact() {
    // f = x^2 y / z + 3: g = (2xy/z, x^2/z, -x^2 y/z^2), H from the same by hand.
    let [x, y, z] = Dual2::<3>::variables([1.5, -2.0, 4.0]);
    let f = x * x * y / z + Dual2::c(3.0);
    assert_eq!(f.v, 1.5 * 1.5 * -2.0 / 4.0 + 3.0);
    assert_eq!(
        f.g,
        [
            2.0 * 1.5 * -2.0 / 4.0,
            1.5 * 1.5 / 4.0,
            -1.5 * 1.5 * -2.0 / 16.0
        ]
    );
    let want = [
        [2.0 * -2.0 / 4.0, 2.0 * 1.5 / 4.0, -2.0 * 1.5 * -2.0 / 16.0],
        [2.0 * 1.5 / 4.0, 0.0, -1.5 * 1.5 / 16.0],
        [
            -2.0 * 1.5 * -2.0 / 16.0,
            -1.5 * 1.5 / 16.0,
            2.0 * 1.5 * 1.5 * -2.0 / 64.0,
        ],
    ];
    for (i, row) in want.iter().enumerate() {
        for (j, w) in row.iter().enumerate() {
            assert!((f.hess(i, j) - w).abs() < 1e-15, "H[{i}][{j}]");
        }
    }
    // atan2 of a circle's point is its angle: d/dt atan2(sin t, cos t) = 1, d2 = 0.
    let [t] = Dual2::<1>::variables([2.0]);
    let a = t.sin().atan2(t.cos());
    assert!(
        (a.v - 2.0).abs() < 1e-15 && (a.g[0] - 1.0).abs() < 1e-15 && a.hess(0, 0).abs() < 1e-15
    );
}

#[test]
fn every_function_matches_finite_differences() {
    let (g, h) = check::<3>(
        &every_function::<f64>,
        &every_function::<Dual2<3>>,
        0.2,
        0.8,
        1,
    );
    assert!(
        g <= 1.0 && h <= 1.0,
        "worst gradient {g:.3}, Hessian {h:.3} of their bounds"
    );
}

#[test]
fn a_glossy_lobe_matches_finite_differences() {
    let (g, h) = check::<4>(
        &ggx_of_angles::<f64>,
        &ggx_of_angles::<Dual2<4>>,
        0.1,
        1.2,
        2,
    );
    assert!(
        g <= 1.0 && h <= 1.0,
        "worst gradient {g:.3}, Hessian {h:.3} of their bounds"
    );
}

/// V3's arithmetic at f64 against glam's DVec3 (the derivative tests run the same V3 code
/// on both sides, so they cannot see a wrong formula, only a wrong derivative).
#[test]
fn v3_agrees_with_glam() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let mut r = || rng.random::<f64>() - 0.5;
    for _ in 0..100 {
        let (a, b) = (
            glam::DVec3::new(r(), r(), r()),
            glam::DVec3::new(r(), r(), r()),
        );
        let (va, vb) = (V3::new(a.x, a.y, a.z), V3::new(b.x, b.y, b.z));
        let close = |u: glam::DVec3, v: glam::DVec3| (u - v).length() <= 1e-15;
        assert!(close(va.cross(vb).value(), a.cross(b)));
        assert!(close((va + vb).value(), a + b) && close((va - vb).value(), a - b));
        assert!(close((-va * 2.0).value(), -a * 2.0));
        assert!(close(va.normalize().value(), a.normalize()));
        assert!(
            (va.dot(vb) - a.dot(b)).abs() <= 1e-15 && (va.length() - a.length()).abs() <= 1e-15
        );
    }
}

/// The warps written over `Real` (`sampling::concentric_disk_r`, `cosine_hemisphere_r`)
/// differentiated: their Jacobian determinants are their densities' reciprocals, pi for
/// the disc (area per unit square) and pi / cos(theta) for the hemisphere (solid angle per
/// unit square: |dw/du0 x dw/du1| for a unit direction w), to 1e-12.
#[test]
fn warps_have_their_densities_as_jacobians() {
    use mlt::sampling::{concentric_disk_r, cosine_hemisphere_r};
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
    for _ in 0..500 {
        let u = [rng.random::<f64>(), rng.random::<f64>()];
        if (u[0] - 0.5).abs() < 1e-3 || (u[1] - 0.5).abs() < 1e-3 {
            continue;
        }
        let [x, y] = concentric_disk_r(Dual2::<2>::variables(u));
        let det = x.g[0] * y.g[1] - x.g[1] * y.g[0];
        assert!(
            (det - std::f64::consts::PI).abs() < 1e-12,
            "disc: {det} at {u:?}"
        );
        let w = cosine_hemisphere_r(Dual2::<2>::variables(u));
        let d = |i: usize| glam::DVec3::new(w.x.g[i], w.y.g[i], w.z.g[i]);
        let sweep = d(0).cross(d(1)).length();
        let want = std::f64::consts::PI / w.z.v;
        assert!(
            (sweep - want).abs() < 1e-12 * want.max(1.0) * 10.0,
            "hemisphere: {sweep} against {want} at {u:?}"
        );
    }
}
