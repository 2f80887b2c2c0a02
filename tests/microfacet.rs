//! Test battery for the microfacet BSDFs (rough conductor, rough dielectric) and their
//! distributions (Beckmann, GGX), in the style of `tests/bsdf.rs`:
//! - D and the visible-normal density integrate to one (the Smith G1 is exact);
//! - visible normals, and the directions the BSDFs sample, match their reported densities
//!   (Pearson chi-square on equal-solid-angle grids), and densities integrate to the
//!   probability that `sample` returns a direction;
//! - sampled values agree with `eval` / `pdf`;
//! - energy: albedos never exceed one without a reason, approach the smooth limits at low
//!   roughness, and the Monte Carlo albedo agrees with quadrature of f cos;
//! - reciprocity: f(wo, wi) = f(wi, wo) for the conductor; for the dielectric the adjoint
//!   identity f_imp(wo, wi) = f_rad(wi, wo) and Veach's generalised reciprocity
//!   f_rad(wo, wi) / eta_o^2 = f_rad(wi, wo) / eta_i^2;
//! - the conductor Fresnel term against closed forms.
//!
//! Fixed seeds; statistical tolerances come from chi-square p-values or standard errors.

mod bsdf_support;

use bsdf_support::*;
use glam::Vec3;
use mlt::bsdf::{
    Bsdf, ConductorFresnel, Distribution, Microfacet, TransportMode, fresnel_conductor,
    fresnel_dielectric,
};
use mlt::color::Rgb;
use mlt::geometry::Frame;
use std::f64::consts::PI;

use TransportMode::{Importance, Radiance};

/// Quadrature points per chi-square cell side: the lobes are narrower than a cell, and cut by
/// the horizon and by total internal reflection, so the midpoint rule needs a fine grid (at
/// 24 or 64 points, quadrature error alone fails the test on grazing lobes; 96 and 192 agree).
const MF_SUB: usize = 96;

/// Azimuth of every outgoing direction in these tests.
const PHI_O: f32 = 0.7;

/// The chi-square grid, with its pole perpendicular to the plane of incidence: all lobes
/// (around the normal, the mirror and the refracted directions) lie in that plane, i.e. on
/// the grid's equator. Equal-cos-theta cells are thin wedges at the pole, where a peaked
/// density is poorly integrated.
fn grid() -> SphereGrid {
    SphereGrid::new(Frame::from_z(Vec3::new(-PHI_O.sin(), PHI_O.cos(), 0.0)))
}

/// The distributions exercised by most tests: both kinds, isotropic and anisotropic.
fn distributions() -> Vec<Microfacet> {
    let mut out = Vec::new();
    for d in [Distribution::Beckmann, Distribution::Ggx] {
        out.push(Microfacet::isotropic(d, 0.2));
        out.push(Microfacet::isotropic(d, 0.5));
        out.push(Microfacet {
            distribution: d,
            alpha_x: 0.15,
            alpha_y: 0.45,
        });
    }
    out
}

/// The distributions of the chi-square tests (fewer: each test integrates densities finely).
fn chi_square_distributions() -> Vec<Microfacet> {
    let mut out = distributions();
    out.retain(|m| m.alpha_x != 0.5);
    out
}

/// Outgoing directions of the chi-square tests: normal, oblique, grazing.
fn chi_square_wos() -> Vec<Vec3> {
    [1.0f32, 0.6, 0.08].iter().map(|&c| dir(c, PHI_O)).collect()
}

/// Outgoing directions: normal, oblique, grazing, at an azimuth off the axes.
fn wos() -> Vec<Vec3> {
    [1.0f32, 0.7, 0.3, 0.08]
        .iter()
        .map(|&c| dir(c, PHI_O))
        .collect()
}

fn conductor(mf: Microfacet) -> Bsdf {
    Bsdf::RoughConductor {
        r: Rgb::new(0.9, 0.7, 0.5),
        fresnel: ConductorFresnel::Complex {
            eta: Rgb::new(0.2, 0.92, 1.1),
            k: Rgb::new(3.9, 2.45, 2.14),
        },
        mf,
    }
}

/// Integral over the upper hemisphere of `f(m)` in solid angle, by the midpoint rule in
/// (theta, phi) with theta refined near the pole where narrow distributions live.
fn hemisphere_integral(f: impl Fn(Vec3) -> f64) -> f64 {
    let (nt, np) = (1500, 192);
    let mut sum = 0.0;
    for i in 0..nt {
        // theta = (pi/2) s^2 concentrates points near the pole; d theta = pi s ds.
        let s = (i as f64 + 0.5) / nt as f64;
        let theta = 0.5 * PI * s * s;
        let dtheta = PI * s / nt as f64;
        for j in 0..np {
            let phi = (j as f64 + 0.5) / np as f64 * 2.0 * PI;
            let m = dir64(theta.cos(), phi);
            sum += f(m) * theta.sin() * dtheta * (2.0 * PI / np as f64);
        }
    }
    sum
}

#[test]
fn distributions_are_normalised() {
    for mf in distributions() {
        // Projected area: integral of D(m) cos(theta_m) dm = 1.
        let projected = hemisphere_integral(|m| f64::from(mf.d(m)) * f64::from(m.z));
        assert!(
            (projected - 1.0).abs() < 2e-3,
            "{mf:?}: integral of D cos = {projected}"
        );
        // Visible normals: integral of D_wo(m) dm = 1 for every wo, which holds only when
        // G1 is the exact Smith function of D.
        for wo in wos() {
            let visible = hemisphere_integral(|m| f64::from(mf.pdf_visible(wo, m)));
            assert!(
                (visible - 1.0).abs() < 3e-3,
                "{mf:?}, wo.z {}: integral of D_wo = {visible}",
                wo.z
            );
        }
    }
}

#[test]
fn masking_limits() {
    for mf in distributions() {
        assert_eq!(mf.g1(Vec3::Z), 1.0, "G1 at the normal");
        assert!(mf.g1(dir(1e-4, 0.3)) < 0.05, "G1 at grazing");
        let mut last = 1.0;
        for i in 1..50 {
            let g = mf.g1(dir(1.0 - i as f32 / 50.0, 0.3));
            assert!(g <= last + 1e-6 && g > 0.0, "G1 must fall towards grazing");
            last = g;
        }
        assert_eq!(
            mf.g1(dir(0.4, 1.0)),
            mf.g1(-dir(0.4, 1.0)),
            "G1(w) = G1(-w)"
        );
    }
}

#[test]
fn visible_normals_match_their_density() {
    let grid = grid();
    for (k, mf) in chi_square_distributions().into_iter().enumerate() {
        for (j, wo) in chi_square_wos().into_iter().enumerate() {
            for wo in [wo, -wo] {
                let r = sampling_chi_square_sub(
                    &grid,
                    MF_SUB,
                    200_000,
                    1000 + 10 * k as u64 + j as u64,
                    |rng| mf.sample_visible(wo, rng.vec2()),
                    |m| f64::from(mf.pdf_visible(wo, m)),
                );
                assert_fits_in_family(&r, 24, &format!("visible normals {mf:?} wo {wo}"));
            }
        }
    }
}

#[test]
fn sampled_directions_match_pdf() {
    let grid = grid();
    let mut seed = 2000;
    for mf in chi_square_distributions() {
        let bsdfs = [
            conductor(mf),
            Bsdf::RoughDielectric { eta: GLASS, mf },
            Bsdf::RoughDielectric {
                eta: 1.0 / 1.33,
                mf,
            },
        ];
        for bsdf in bsdfs {
            for wo in chi_square_wos() {
                for wo in [wo, -wo] {
                    seed += 1;
                    let r = sampling_chi_square_sub(
                        &grid,
                        MF_SUB,
                        200_000,
                        seed,
                        |rng| {
                            bsdf.sample_local(wo, rng.f32(), rng.vec2(), Radiance)
                                .map(|s| s.wi)
                        },
                        |wi| f64::from(bsdf.pdf_local(wo, wi)),
                    );
                    assert_fits_in_family(&r, 72, &format!("{bsdf:?} wo {wo}"));
                }
            }
        }
    }
}

#[test]
fn sampled_values_agree_with_eval_and_pdf() {
    let mut rng = Uniform::new(3000);
    let mut checked = 0;
    for mf in distributions() {
        for bsdf in [conductor(mf), Bsdf::RoughDielectric { eta: GLASS, mf }] {
            for k in 0..20_000 {
                let mode = if k % 2 == 0 { Radiance } else { Importance };
                let wo = rng.sphere();
                let Some(s) = bsdf.sample_local(wo, rng.f32(), rng.vec2(), mode) else {
                    continue;
                };
                assert!(!s.delta && s.f.is_finite() && s.pdf.is_finite());
                if wo.z.abs() < 1e-3 || s.wi.z.abs() < 1e-3 {
                    continue;
                }
                let f = bsdf.eval_local(wo, s.wi, mode);
                let pdf = bsdf.pdf_local(wo, s.wi);
                assert_rgb_rel_eq(s.f, f, 1e-3, "sample f vs eval");
                assert_rel_eq(s.pdf, pdf, 1e-3, "sample pdf vs pdf_local");
                checked += 1;
            }
        }
    }
    assert!(checked > 100_000, "only {checked} samples checked");
}

/// Monte Carlo albedo from the sampler: mean of f |cos| / pdf (lost samples count zero).
fn sampled_albedo(bsdf: Bsdf, wo: Vec3, mode: TransportMode, n: usize, seed: u64) -> MeanVar {
    let mut rng = Uniform::new(seed);
    let mut acc = MeanVar::default();
    for _ in 0..n {
        let w = bsdf
            .sample_local(wo, rng.f32(), rng.vec2(), mode)
            .map_or(0.0, |s| s.weight(s.wi.z).luminance());
        acc.push(f64::from(w));
    }
    acc
}

#[test]
fn pdf_integrates_to_acceptance_rate() {
    let mut seed = 4000;
    for mf in distributions() {
        for bsdf in [conductor(mf), Bsdf::RoughDielectric { eta: GLASS, mf }] {
            for wo in wos() {
                seed += 1;
                let mut rng = Uniform::new(seed);
                let mut accepted = MeanVar::default();
                for _ in 0..100_000 {
                    let ok = bsdf
                        .sample_local(wo, rng.f32(), rng.vec2(), Radiance)
                        .is_some();
                    accepted.push(if ok { 1.0 } else { 0.0 });
                }
                let integral = hemisphere_integral(|w| f64::from(bsdf.pdf_local(wo, w)))
                    + hemisphere_integral(|w| f64::from(bsdf.pdf_local(wo, -w)));
                accepted.assert_mean(integral, 3e-3, &format!("{bsdf:?} wo {wo}: integral"));
            }
        }
    }
}

#[test]
fn albedo_matches_quadrature_and_is_bounded() {
    let mut seed = 5000;
    for mf in distributions() {
        let mirror = Bsdf::RoughConductor {
            r: Rgb::ONE,
            fresnel: ConductorFresnel::One,
            mf,
        };
        for bsdf in [mirror, Bsdf::RoughDielectric { eta: GLASS, mf }] {
            for wo in wos() {
                seed += 1;
                // Importance mode: no radiance compression, so the albedo is a fraction of
                // power and must not exceed one.
                let mc = sampled_albedo(bsdf, wo, Importance, 100_000, seed);
                let quad = |sign: f32| {
                    hemisphere_integral(|w| {
                        let wi = w * sign;
                        f64::from(bsdf.eval_local(wo, wi, Importance).luminance() * wi.z.abs())
                    })
                };
                let integral = quad(1.0) + quad(-1.0);
                mc.assert_mean(integral, 3e-3, &format!("{bsdf:?} wo {wo}: albedo"));
                assert!(
                    mc.mean <= 1.0 + N_SE * mc.std_error() + 1e-6,
                    "{bsdf:?} wo {wo}: albedo {} > 1",
                    mc.mean
                );
            }
        }
    }
}

/// At low roughness the rough BSDFs approach their smooth limits: a perfect mirror reflects
/// everything, and a glass interface reflects F(cos) and transmits 1 - F.
#[test]
fn low_roughness_approaches_smooth_limits() {
    for d in [Distribution::Beckmann, Distribution::Ggx] {
        let mf = Microfacet::isotropic(d, 0.02);
        let wo = dir(0.8, 0.4);
        let mirror = Bsdf::RoughConductor {
            r: Rgb::ONE,
            fresnel: ConductorFresnel::One,
            mf,
        };
        let a = sampled_albedo(mirror, wo, Importance, 50_000, 6000);
        assert!(
            (a.mean - 1.0).abs() < 0.01,
            "{d:?}: mirror albedo {}",
            a.mean
        );
        let glass = Bsdf::RoughDielectric { eta: GLASS, mf };
        let mut rng = Uniform::new(6001);
        let (mut refl, mut trans) = (MeanVar::default(), MeanVar::default());
        for _ in 0..50_000 {
            let (r, t) = match glass.sample_local(wo, rng.f32(), rng.vec2(), Importance) {
                Some(s) if s.wi.z > 0.0 => (s.weight(s.wi.z).r, 0.0),
                Some(s) => (0.0, s.weight(s.wi.z).r),
                None => (0.0, 0.0),
            };
            refl.push(f64::from(r));
            trans.push(f64::from(t));
        }
        let f = f64::from(fresnel_dielectric(wo.z, GLASS));
        assert!(
            (refl.mean - f).abs() < 0.01,
            "{d:?}: R {} vs F {f}",
            refl.mean
        );
        assert!(
            (trans.mean - (1.0 - f)).abs() < 0.01,
            "{d:?}: T {} vs 1 - F {}",
            trans.mean,
            1.0 - f
        );
    }
}

/// Radiance transport into glass is compressed by 1 / eta^2 relative to importance, sample by
/// sample; reflection is the same in both modes.
#[test]
fn radiance_compression_at_refraction() {
    let mf = Microfacet::isotropic(Distribution::Ggx, 0.3);
    let glass = Bsdf::RoughDielectric { eta: GLASS, mf };
    let mut rng = Uniform::new(7000);
    for _ in 0..20_000 {
        let wo = rng.sphere();
        let wi = rng.sphere();
        let (rad, imp) = (
            glass.eval_local(wo, wi, Radiance).r,
            glass.eval_local(wo, wi, Importance).r,
        );
        if wo.z * wi.z > 0.0 {
            assert_eq!(rad, imp, "reflection depends on the mode");
        } else {
            let etap = if wo.z > 0.0 { GLASS } else { 1.0 / GLASS };
            assert_rel_eq(
                rad,
                imp / (etap * etap),
                1e-5,
                "radiance = importance / etap^2",
            );
        }
    }
}

#[test]
fn conductor_is_reciprocal() {
    let mut rng = Uniform::new(8000);
    for mf in distributions() {
        let bsdf = conductor(mf);
        for _ in 0..20_000 {
            let (a, b) = (rng.sphere(), rng.sphere());
            let (fab, fba) = (
                bsdf.eval_local(a, b, Radiance),
                bsdf.eval_local(b, a, Radiance),
            );
            assert_rgb_rel_eq(fab, fba, 1e-4, "f(a, b) vs f(b, a)");
            assert_eq!(fab, bsdf.eval_local(a, b, Importance), "mode dependence");
        }
    }
}

/// True when (wo, wi) refract through their half vector h near grazing on h (either side),
/// i.e. near the critical angle inside, where 1 - F falls to zero with infinite slope and f32
/// rounding of h is amplified (to several percent at |wo.h| ~ 0.002).
fn near_critical(eta: f32, wo: Vec3, wi: Vec3) -> bool {
    if wo.z * wi.z >= 0.0 {
        return false;
    }
    let etap = if wo.z > 0.0 { eta } else { 1.0 / eta };
    let h = (wo + wi * etap).normalize();
    wo.dot(h).abs().min(wi.dot(h).abs()) < 0.1
}

/// For a pair on opposite sides (wo on the side of index eta_o, wi on eta_i):
/// f_imp(wo, wi) = f_rad(wi, wo) (the adjoint), and f_rad(wo, wi) / eta_o^2 =
/// f_rad(wi, wo) / eta_i^2 (Veach thesis eq. 5.14).
#[test]
fn dielectric_generalised_reciprocity() {
    let mut rng = Uniform::new(9000);
    let mut checked = 0;
    for mf in distributions() {
        for eta in [GLASS, 1.0 / 1.33] {
            let bsdf = Bsdf::RoughDielectric { eta, mf };
            let side = |w: Vec3| if w.z > 0.0 { 1.0 } else { eta };
            for _ in 0..20_000 {
                let (wo, wi) = (rng.sphere(), rng.sphere());
                let f_rad = bsdf.eval_local(wo, wi, Radiance).r;
                let f_rad_back = bsdf.eval_local(wi, wo, Radiance).r;
                let f_imp = bsdf.eval_local(wo, wi, Importance).r;
                // Away from total internal reflection's edge, where F jumps.
                // and away from the far tails of D, where a rounding of h is amplified by
                // the steep exponent (relative error ~ d(tan^2) / alpha^2).
                if f_rad < 1e-3 || f_rad_back < 1e-3 || near_critical(eta, wo, wi) {
                    continue;
                }
                assert_rel_eq(
                    f_imp,
                    f_rad_back,
                    2e-3,
                    "adjoint f_imp(wo, wi) = f_rad(wi, wo)",
                );
                let (eo, ei) = (side(wo), side(wi));
                assert_rel_eq(
                    f_rad / (eo * eo),
                    f_rad_back / (ei * ei),
                    2e-3,
                    "Veach 5.14",
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 50_000, "only {checked} pairs checked");
}

/// Through a surface with a tilted shading normal, radiance and importance throughput agree
/// (the identity of `shading_normal_adjoint_is_reciprocal` in `tests/bsdf.rs`), for the rough
/// conductor and the rough dielectric.
#[test]
fn shading_normal_adjoint_holds_for_microfacets() {
    let mf = Microfacet::isotropic(Distribution::Ggx, 0.3);
    let mut rng = Uniform::new(9500);
    let mut checked = 0;
    for bsdf in [conductor(mf), Bsdf::RoughDielectric { eta: GLASS, mf }] {
        let sb = tilted(bsdf, test_ng(), 25f32.to_radians(), 1.0);
        let (ns, ng) = (sb.shading.n, sb.ng);
        for _ in 0..20_000 {
            let (a, b) = (rng.sphere(), rng.sphere());
            let lhs = sb.f(a, b, Radiance).r * b.dot(ns).abs() / b.dot(ng).abs();
            let rhs = sb.f(b, a, Importance).r * a.dot(ns).abs() / a.dot(ng).abs();
            let (lo, li) = (sb.shading.to_local(a), sb.shading.to_local(b));
            if lhs < 1e-3 && rhs < 1e-3 || near_critical(GLASS, lo, li) {
                continue;
            }
            if b.dot(ns).abs() < 1e-2 || a.dot(ns).abs() < 1e-2 {
                continue;
            }
            assert_rel_eq(lhs, rhs, 2e-3, &format!("{bsdf:?} throughput identity"));
            checked += 1;
        }
    }
    assert!(checked > 10_000, "only {checked} pairs checked");
}

#[test]
fn conductor_fresnel_closed_forms() {
    for (eta, k) in [(0.2f32, 3.9f32), (1.65, 9.2), (2.87, 3.03)] {
        let normal = ((eta - 1.0).powi(2) + k * k) / ((eta + 1.0).powi(2) + k * k);
        assert_rel_eq(
            fresnel_conductor(1.0, eta, k),
            normal,
            1e-5,
            "normal incidence",
        );
        assert!(
            (fresnel_conductor(1e-6, eta, k) - 1.0).abs() < 1e-4,
            "grazing"
        );
    }
    // Without absorption the conductor formula is the dielectric one.
    for i in 1..=20 {
        let c = i as f32 / 20.0;
        assert_rel_eq(
            fresnel_conductor(c, 1.5, 0.0),
            fresnel_dielectric(c, 1.5),
            1e-4,
            "k = 0 is a dielectric",
        );
    }
    assert_eq!(ConductorFresnel::One.eval(0.3), Rgb::ONE);
    // Unit-test the named table against the explicit values the shared scenes use (Al).
    let al = ConductorFresnel::named("Al").unwrap();
    assert_eq!(
        al,
        ConductorFresnel::Complex {
            eta: Rgb::new(1.65746, 0.880369, 0.521229),
            k: Rgb::new(9.22387, 6.26952, 4.837),
        }
    );
}

/// Extreme parameters never produce NaN or infinity, and the albedo stays at most one:
/// roughness from just above the smooth cut-off to 1, indices near 1 and high, every
/// direction including the horizon.
#[test]
fn extreme_parameters_stay_finite() {
    let mut rng = Uniform::new(9900);
    for d in [Distribution::Beckmann, Distribution::Ggx] {
        for alpha in [1.1e-3f32, 0.01, 0.5, 1.0] {
            let mf = Microfacet::isotropic(d, alpha);
            for bsdf in [
                conductor(mf),
                Bsdf::RoughDielectric { eta: 1.0001, mf },
                Bsdf::RoughDielectric { eta: 3.0, mf },
                Bsdf::RoughDielectric { eta: 1.0 / 3.0, mf },
            ] {
                let mut albedo = MeanVar::default();
                for k in 0..20_000 {
                    let wo = if k % 10 == 0 {
                        dir(1e-6, rng.f32() * std::f32::consts::TAU)
                    } else {
                        rng.sphere()
                    };
                    let mode = if k % 2 == 0 { Radiance } else { Importance };
                    let wi = rng.sphere();
                    let f = bsdf.eval_local(wo, wi, mode);
                    let p = bsdf.pdf_local(wo, wi);
                    assert!(f.is_finite() && p.is_finite() && p >= 0.0, "{bsdf:?}");
                    let w = match bsdf.sample_local(wo, rng.f32(), rng.vec2(), Importance) {
                        Some(s) => {
                            assert!(s.f.is_finite() && s.pdf.is_finite() && s.pdf > 0.0);
                            assert!((s.wi.length() - 1.0).abs() < 1e-4, "{bsdf:?}: {}", s.wi);
                            s.weight(s.wi.z).r
                        }
                        None => 0.0,
                    };
                    assert!(w.is_finite(), "{bsdf:?}: weight {w}");
                    albedo.push(f64::from(w));
                }
                assert!(
                    albedo.mean <= 1.0 + N_SE * albedo.std_error() + 1e-6,
                    "{bsdf:?}: albedo {}",
                    albedo.mean
                );
            }
        }
    }
}
