//! Statistical and analytic test battery for the BSDFs of `mlt::bsdf`.
//!
//! What is checked:
//! - sampling matches the density it reports (Pearson chi-square goodness-of-fit on an
//!   equal-solid-angle grid of 20 x 20 cells over the whole sphere, i.e. 10 x 20 per
//!   hemisphere, expected counts from numerically integrating `pdf`), natively and through a
//!   [`SurfaceBsdf`] with a tilted shading normal;
//! - `pdf` integrates to the probability that `sample` returns a direction;
//! - the returned sample is consistent with `eval`/`f` and `pdf`;
//! - energy: albedos (Monte Carlo, tolerance from the sample standard error) and the exact
//!   lobe weights of the delta BSDFs, including the radiance compression at refraction;
//! - the dielectric: lobe probabilities, mirror and Snell geometry, total internal
//!   reflection, Fresnel identities;
//! - generalised reciprocity (Veach's thesis, chapter 5) and the adjoint shading-normal
//!   correction (thesis eq. 5.20), including rejection of light leaks.
//!
//! Every random test uses a fixed seed, so runs are reproducible. Statistical tolerances are
//! derived from the samples (a chi-square p-value threshold, or a number of standard errors
//! computed from the samples); deterministic checks use f32 rounding tolerances, justified
//! where they are not obvious. Mutating the BSDF code (wrong pdf normalisation, missing or
//! inverted corrections, wrong eta powers, swapped Fresnel terms, missing leak checks, ...)
//! makes at least one test here fail; `chi_square_rejects_wrong_density` checks that the
//! goodness-of-fit machinery has the power to notice.

mod bsdf_support;

use TransportMode::{Importance, Radiance};
use bsdf_support::*;
use glam::{Vec2, Vec3};
use mlt::bsdf::{
    Bsdf, BsdfSample, ConductorFresnel, SurfaceBsdf, TransportMode, fresnel_dielectric, refract,
};
use mlt::color::Rgb;
use mlt::geometry::Frame;
use std::f64::consts::PI;

// ---------------------------------------------------------------------------------------------
// 0. The statistical machinery itself
// ---------------------------------------------------------------------------------------------

/// The chi-square tail matches tabulated critical values.
#[test]
fn chi_square_tail_matches_tables() {
    // (critical value, degrees of freedom, upper tail probability), from standard tables; the
    // 400-dof values were computed from the closed form for even dof,
    // Q(k, t) = exp(-t) sum_{j<k} t^j / j!.
    let table = [
        (3.841_459, 1, 0.05),
        (10.827_566, 1, 0.001),
        (18.307_038, 10, 0.05),
        (29.588_298, 10, 0.001),
        (124.342_113, 100, 0.05),
        (149.449_252, 100, 0.001),
        (447.632_468, 400, 0.05),
        (493.131_759, 400, 0.001),
    ];
    for (x, dof, p) in table {
        let q = chi_square_sf(x, dof);
        assert!(
            (q - p).abs() < 1e-4 * p.max(1e-2),
            "chi-square sf({x}, {dof}) = {q}, expected {p}"
        );
    }
}

/// The goodness-of-fit test has power: cosine-weighted samples are rejected against a
/// uniform hemisphere density and against a slightly sharper cosine lobe.
#[test]
fn chi_square_rejects_wrong_density() {
    let bsdf = Bsdf::Diffuse { r: Rgb::ONE };
    let wo = dir(0.6, 0.3);
    let grid = SphereGrid::new(identity_frame());
    let sample = |rng: &mut Uniform| {
        bsdf.sample_local(wo, rng.f32(), rng.vec2(), Radiance)
            .map(|s| s.wi)
    };
    let uniform = |w: Vec3| if w.z > 0.0 { 0.5 / PI } else { 0.0 };
    let r = sampling_chi_square(&grid, 200_000, 1, sample, uniform);
    assert!(r.p_value < ALPHA, "uniform density not rejected: {r}");
    // cos^k normalised: (k + 1) / (2 pi) cos^k; k = 1.1 is a 10% change in the exponent.
    let k = 1.1;
    let sharper = |w: Vec3| {
        if w.z > 0.0 {
            (k + 1.0) / (2.0 * PI) * f64::from(w.z).powf(k)
        } else {
            0.0
        }
    };
    let r = sampling_chi_square(&grid, 1_000_000, 2, sample, sharper);
    assert!(r.p_value < ALPHA, "cos^1.1 density not rejected: {r}");
}

/// `Frame::from_z`, on which `SurfaceBsdf` relies, is orthonormal, right-handed and inverts.
#[test]
fn frame_is_orthonormal() {
    let mut rng = Uniform::new(3);
    let mut normals: Vec<Vec3> = (0..10_000).map(|_| rng.sphere()).collect();
    normals.extend([
        Vec3::Z,
        -Vec3::Z,
        Vec3::X,
        Vec3::new(1e-4, 0.0, -1.0).normalize(),
    ]);
    for n in normals {
        let f = Frame::from_z(n);
        for (a, b) in [(f.s, f.t), (f.t, f.n), (f.n, f.s)] {
            assert!(a.dot(b).abs() < 1e-5, "frame of {n} not orthogonal");
        }
        for v in [f.s, f.t, f.n] {
            assert!((v.length() - 1.0).abs() < 1e-5, "frame of {n} not unit");
        }
        assert!(
            (f.s.cross(f.t) - f.n).length() < 1e-5,
            "frame of {n} left-handed"
        );
        let v = Vec3::new(0.3, -0.4, 0.5);
        assert!((f.to_local(f.to_world(v)) - v).length() < 1e-5);
        assert!((f.to_local(n) - Vec3::Z).length() < 1e-5);
    }
}

// ---------------------------------------------------------------------------------------------
// 1. Chi-square goodness of fit of diffuse sampling
// ---------------------------------------------------------------------------------------------

/// Native diffuse sampling matches `pdf_local`, on both sides of the surface.
#[test]
fn diffuse_sampling_matches_pdf() {
    let bsdf = Bsdf::Diffuse {
        r: Rgb::new(0.2, 0.5, 0.8),
    };
    let grid = SphereGrid::new(identity_frame());
    let wos = [
        Vec3::Z,
        dir(0.5, 1.0),
        dir(0.02, 2.0),
        dir(-0.3, 4.0),
        dir(-0.97, 0.5),
        -Vec3::Z,
    ];
    for (k, wo) in wos.into_iter().enumerate() {
        let r = sampling_chi_square(
            &grid,
            500_000,
            100 + k as u64,
            |rng| {
                bsdf.sample_local(wo, rng.f32(), rng.vec2(), Radiance)
                    .map(|s| s.wi)
            },
            |wi| f64::from(bsdf.pdf_local(wo, wi)),
        );
        assert_fits(&r, &format!("diffuse, wo = {wo}"));
    }
}

/// Diffuse sampling through a `SurfaceBsdf` whose shading normal is tilted 40 degrees from
/// the geometric one matches `SurfaceBsdf::pdf`, including the mass lost to rejection.
/// Histograms are taken about the geometric normal, so that the rejection boundary (the
/// geometric horizon) is a cell boundary.
#[test]
fn tilted_diffuse_sampling_matches_pdf() {
    let ng = test_ng();
    let sb = tilted(Bsdf::Diffuse { r: Rgb::ONE }, ng, 40f32.to_radians(), 1.0);
    let g = Frame::from_z(ng);
    let grid = SphereGrid::new(g);
    let ns = sb.shading.n;
    // (wo, mode): both normals agreeing, from above and below, and wo between the horizons.
    let mut cases = vec![
        (g.to_world(dir(0.8, 2.0)), Radiance),
        (g.to_world(dir(0.3, 1.0 + std::f32::consts::PI)), Importance),
        (g.to_world(dir(-0.6, 0.5)), Radiance),
    ];
    let between = g.to_world(dir(0.1, 1.0 + std::f32::consts::PI));
    assert!(between.dot(ng) > 0.0 && between.dot(ns) < 0.0);
    cases.push((between, Importance));
    for (k, (wo, mode)) in cases.into_iter().enumerate() {
        let r = sampling_chi_square(
            &grid,
            500_000,
            200 + k as u64,
            |rng| sb.sample(wo, rng.f32(), rng.vec2(), mode).map(|s| s.wi),
            |wi| f64::from(sb.pdf(wo, wi)),
        );
        assert_fits(
            &r,
            &format!(
                "tilted diffuse, wo.ng = {}, wo.ns = {}",
                wo.dot(ng),
                wo.dot(ns)
            ),
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 2. The pdf integrates to the probability of a valid sample
// ---------------------------------------------------------------------------------------------

/// Quadrature error allowed on a sphere integral of a density (the midpoint rule is exact for
/// the native cosine density, which is linear in cos theta; the tilted density has a kink).
const QUADRATURE_TOL: f64 = 2e-4;

#[test]
fn diffuse_pdf_integrates_to_one() {
    let bsdf = Bsdf::Diffuse { r: Rgb::ONE };
    let grid = SphereGrid::new(identity_frame());
    let mut rng = Uniform::new(300);
    for wo in [Vec3::Z, dir(0.4, 0.2), dir(0.01, 3.0), dir(-0.7, 5.0)] {
        let integral = grid.integrate_sphere(8, |wi| f64::from(bsdf.pdf_local(wo, wi)));
        assert!(
            (integral - 1.0).abs() < QUADRATURE_TOL,
            "diffuse pdf for wo = {wo} integrates to {integral}"
        );
        // Every sample is valid, so the integral must be 1 and not the acceptance rate.
        let lost = (0..100_000)
            .filter(|_| {
                bsdf.sample_local(wo, rng.f32(), rng.vec2(), Radiance)
                    .is_none()
            })
            .count();
        assert!(
            lost <= 2,
            "diffuse sample_local lost {lost} of 100000 samples"
        );
    }
}

/// Through a tilted shading frame part of the samples is rejected; the pdf must integrate to
/// the acceptance probability, which is estimated from samples (binomial standard error).
#[test]
fn tilted_diffuse_pdf_integrates_to_acceptance_rate() {
    let ng = test_ng();
    let g = Frame::from_z(ng);
    let grid = SphereGrid::new(g);
    let mut rng = Uniform::new(301);
    for (k, tilt) in [20f32, 45.0, 70.0].into_iter().enumerate() {
        let sb = tilted(Bsdf::Diffuse { r: Rgb::ONE }, ng, tilt.to_radians(), 0.7);
        for wo in [
            g.to_world(dir(0.5, 0.7 + std::f32::consts::PI)),
            g.to_world(dir(-0.2, 0.7)),
        ] {
            let integral = grid.integrate_sphere(8, |wi| f64::from(sb.pdf(wo, wi)));
            let n = 400_000;
            let accepted = (0..n)
                .filter(|_| sb.sample(wo, rng.f32(), rng.vec2(), Radiance).is_some())
                .count();
            let p = accepted as f64 / n as f64;
            let se = (p * (1.0 - p) / n as f64).sqrt();
            assert!(
                p < 1.0 && p > 0.0,
                "case {k}: expected some rejection, acceptance {p}"
            );
            assert!(
                (integral - p).abs() <= N_SE * se + QUADRATURE_TOL,
                "tilt {tilt}, wo = {wo}: pdf integrates to {integral}, acceptance {p} (SE {se})"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 3. The sampled value agrees with eval and pdf
// ---------------------------------------------------------------------------------------------

/// For non-delta samples: `f` equals `eval`, `pdf` equals `pdf`, and the weight equals
/// f |cos| / pdf recomputed from `eval`/`pdf` (natively and through a tilted `SurfaceBsdf`
/// in both modes).
#[test]
fn sampled_weight_matches_eval_and_pdf() {
    const REL: f32 = 1e-4;
    let bsdf = Bsdf::Diffuse {
        r: Rgb::new(0.3, 0.6, 0.9),
    };
    let mut rng = Uniform::new(400);
    for _ in 0..50_000 {
        let wo = rng.sphere();
        let Some(s) = bsdf.sample_local(wo, rng.f32(), rng.vec2(), Radiance) else {
            continue;
        };
        assert!(!s.delta);
        let f = bsdf.eval_local(wo, s.wi, Radiance);
        let pdf = bsdf.pdf_local(wo, s.wi);
        assert_rgb_rel_eq(s.f, f, REL, "diffuse sample f vs eval");
        assert_rel_eq(s.pdf, pdf, REL, "diffuse sample pdf vs pdf_local");
        assert_rgb_rel_eq(
            s.weight(s.wi.z),
            f * (s.wi.z.abs() / pdf),
            REL,
            "diffuse weight",
        );
    }

    let sb = tilted(bsdf, test_ng(), 35f32.to_radians(), 2.0);
    let ns = sb.shading.n;
    let mut checked = 0;
    for k in 0..100_000 {
        let mode = if k % 2 == 0 { Radiance } else { Importance };
        let wo = rng.sphere();
        let Some(s) = sb.sample(wo, rng.f32(), rng.vec2(), mode) else {
            continue;
        };
        let cos = s.wi.dot(ns);
        // The sample's pdf uses the local direction before it is mapped to world space and
        // renormalised; `pdf` recomputes it from the world direction. Near the shading horizon
        // that rounding (~1e-7 absolute) is no longer small relative to cos.
        if cos.abs() < 1e-3 {
            continue;
        }
        let f = sb.f(wo, s.wi, mode);
        let pdf = sb.pdf(wo, s.wi);
        assert!(pdf > 0.0, "sampled direction has pdf 0");
        assert_rgb_rel_eq(s.f, f, REL, "tilted sample f vs f");
        assert_rel_eq(s.pdf, pdf, REL, "tilted sample pdf vs pdf");
        assert_rgb_rel_eq(s.weight(cos), f * (cos.abs() / pdf), REL, "tilted weight");
        checked += 1;
    }
    assert!(checked > 50_000, "only {checked} samples checked");
}

/// Delta lobes are invisible to `eval`/`pdf` and flagged as delta when sampled.
#[test]
fn delta_lobes_have_no_density() {
    let mut rng = Uniform::new(401);
    for bsdf in [
        Bsdf::Conductor {
            r: Rgb::ONE,
            fresnel: ConductorFresnel::One,
        },
        Bsdf::Dielectric { eta: GLASS },
    ] {
        assert!(bsdf.is_delta());
        for _ in 0..1000 {
            let wo = rng.sphere();
            let Some(s) = bsdf.sample_local(wo, rng.f32(), rng.vec2(), Radiance) else {
                continue;
            };
            assert!(s.delta, "{bsdf:?} sample not flagged delta");
            assert!(bsdf.eval_local(wo, s.wi, Radiance).is_black());
            assert_eq!(bsdf.pdf_local(wo, s.wi), 0.0);
        }
    }
    assert!(!Bsdf::Diffuse { r: Rgb::ONE }.is_delta());
}

// ---------------------------------------------------------------------------------------------
// 4. Energy conservation
// ---------------------------------------------------------------------------------------------

/// The diffuse albedo equals r, both as the mean sample weight and as the integral of
/// f |cos| estimated with uniform sphere sampling (which does not trust `sample_local`).
#[test]
fn diffuse_albedo_is_r() {
    let r = Rgb::new(0.25, 0.5, 0.95);
    let bsdf = Bsdf::Diffuse { r };
    let mut rng = Uniform::new(500);
    for wo in [dir(0.9, 0.1), dir(0.1, 2.0), dir(-0.5, 3.0)] {
        let n = 200_000;
        let mut weights = RgbMeanVar::default();
        let mut integral = RgbMeanVar::default();
        for _ in 0..n {
            let w = bsdf
                .sample_local(wo, rng.f32(), rng.vec2(), Radiance)
                .map_or(Rgb::ZERO, |s| s.weight(s.wi.z));
            weights.push(w);
            let wi = rng.sphere();
            integral.push(bsdf.eval_local(wo, wi, Radiance) * (wi.z.abs() * 4.0 * PI as f32));
        }
        // Every weight is r up to rounding, so the standard error vanishes; allow f32
        // rounding on top.
        weights.assert_mean(r, 1e-5, &format!("diffuse mean weight, wo = {wo}"));
        integral.assert_mean(r, 0.0, &format!("diffuse albedo integral, wo = {wo}"));
    }
}

/// The mirror's single lobe has weight exactly r and reflects about the normal.
#[test]
fn mirror_weight_is_r() {
    let r = Rgb::new(0.9, 0.7, 0.4);
    let bsdf = Bsdf::Conductor {
        r,
        fresnel: ConductorFresnel::One,
    };
    let mut rng = Uniform::new(501);
    for _ in 0..10_000 {
        let wo = rng.sphere();
        let s = bsdf
            .sample_local(wo, rng.f32(), rng.vec2(), Radiance)
            .expect("the mirror always reflects");
        assert_eq!(s.wi, Vec3::new(-wo.x, -wo.y, wo.z));
        assert_eq!(s.pdf, 1.0);
        assert_rgb_rel_eq(s.weight(s.wi.z), r, 1e-6, "mirror weight");
    }
}

/// Index of refraction on the side of `w` (outside: 1, inside: eta).
fn eta_side(w: Vec3, eta: f32) -> f32 {
    if w.z > 0.0 { 1.0 } else { eta }
}

/// In importance transport both dielectric lobes have weight 1, so the albedo is exactly
/// F + (1 - F) = 1. In radiance transport refraction scales by (eta_wo / eta_wi)^2: looking
/// out of the glass (wo inside, eta = 1.5) the refracted weight is eta^2 = 2.25 and the
/// albedo F + (1 - F) eta^2 exceeds 1; looking into the glass it is F + (1 - F) / eta^2.
#[test]
fn dielectric_energy() {
    let bsdf = Bsdf::Dielectric { eta: GLASS };
    let mut rng = Uniform::new(502);
    for cos in [0.95f32, 0.5, 0.1, -0.99, -0.8] {
        let wo = dir(cos, 1.3);
        let fr = fresnel_dielectric(cos, GLASS);
        assert!(fr < 1.0, "cos {cos} is beyond the critical angle");
        let n = 100_000;
        let (mut importance, mut radiance) = (MeanVar::default(), MeanVar::default());
        for _ in 0..n {
            let uc = rng.f32();
            let s = bsdf
                .sample_local(wo, uc, rng.vec2(), Importance)
                .expect("no TIR, the dielectric always scatters");
            let w = s.weight(s.wi.z).r;
            assert_rel_eq(w, 1.0, 1e-5, "importance-mode lobe weight");
            importance.push(f64::from(w));

            let s = bsdf
                .sample_local(wo, uc, rng.vec2(), Radiance)
                .expect("no TIR, the dielectric always scatters");
            let w = s.weight(s.wi.z).r;
            let expected = if s.wi.z * wo.z > 0.0 {
                1.0
            } else {
                (eta_side(wo, GLASS) / eta_side(s.wi, GLASS)).powi(2)
            };
            assert_rel_eq(w, expected, 1e-5, "radiance-mode lobe weight");
            radiance.push(f64::from(w));
        }
        importance.assert_mean(1.0, 1e-6, &format!("importance albedo, cos {cos}"));
        let t = f64::from((eta_side(wo, GLASS) / eta_side(-wo, GLASS)).powi(2));
        let fr = f64::from(fr);
        radiance.assert_mean(
            fr + (1.0 - fr) * t,
            1e-6,
            &format!("radiance albedo, cos {cos}"),
        );
        if cos < 0.0 {
            // Radiance gains eta^2 when it leaves the glass towards a camera inside it.
            assert!(radiance.mean > 1.0 + N_SE * radiance.std_error());
        } else {
            assert!(radiance.mean < 1.0 - N_SE * radiance.std_error());
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 5. Dielectric lobes, geometry and Fresnel
// ---------------------------------------------------------------------------------------------

/// Reflections occur with probability F (binomial tolerance); reflected directions mirror wo,
/// refracted ones satisfy Snell's law in the plane of incidence; pdfs are the lobe
/// probabilities.
#[test]
fn dielectric_lobes_and_geometry() {
    let mut rng = Uniform::new(600);
    for eta in [GLASS, 1.33, 1.0 / GLASS] {
        let bsdf = Bsdf::Dielectric { eta };
        for (k, cos) in [1.0f32, 0.8, 0.4, 0.05, -0.999, -0.9, -0.2]
            .into_iter()
            .enumerate()
        {
            let wo = dir(cos, 0.4 + k as f32);
            let fr = fresnel_dielectric(wo.z, eta);
            if fr >= 1.0 {
                continue; // total internal reflection, tested below
            }
            let n = 50_000;
            let mut reflections = 0;
            for _ in 0..n {
                let s = bsdf
                    .sample_local(wo, rng.f32(), rng.vec2(), Radiance)
                    .expect("no TIR, the dielectric always scatters");
                assert!(s.delta && (s.wi.length() - 1.0).abs() < 1e-5);
                if s.wi.z * wo.z > 0.0 {
                    reflections += 1;
                    assert_eq!(s.wi, Vec3::new(-wo.x, -wo.y, wo.z), "mirror direction");
                    assert_eq!(s.pdf, fr, "reflection pdf");
                } else {
                    assert_eq!(s.pdf, 1.0 - fr, "refraction pdf");
                    check_snell(wo, s.wi, eta);
                }
            }
            let p = f64::from(fr);
            let se = (p * (1.0 - p) / f64::from(n)).sqrt();
            let frac = f64::from(reflections) / f64::from(n);
            assert!(
                (frac - p).abs() <= N_SE * se + 1.0 / f64::from(n),
                "eta {eta}, cos {cos}: reflected fraction {frac}, F = {p}"
            );
        }
    }
}

/// Snell's law eta_o sin_o = eta_i sin_i, with wi on the other side and in the plane of
/// incidence, on the opposite azimuth.
fn check_snell(wo: Vec3, wi: Vec3, eta: f32) {
    assert!(wo.z * wi.z < 0.0, "refraction stays on the side of wo");
    let sin_o = wo.truncate().length();
    let sin_i = wi.truncate().length();
    let lhs = eta_side(wo, eta) * sin_o;
    let rhs = eta_side(wi, eta) * sin_i;
    assert!(
        (lhs - rhs).abs() < 1e-5,
        "Snell: {lhs} != {rhs} (wo {wo}, wi {wi}, eta {eta})"
    );
    // Plane of incidence: wi.xy = -k wo.xy with k >= 0.
    let (a, b) = (wo.truncate(), wi.truncate());
    assert!(a.perp_dot(b).abs() < 1e-5 && a.dot(b) <= 1e-6, "off-plane");
}

/// `refract` agrees with Snell's law, returns None exactly beyond the critical angle, and
/// refracting back recovers the original direction.
#[test]
fn refract_is_snell_and_invertible() {
    let mut rng = Uniform::new(601);
    for eta in [GLASS, 1.0 / GLASS] {
        let sin_critical = 1.0 / eta; // from the inside, eta_wo = eta
        for _ in 0..20_000 {
            let wo = rng.sphere();
            let etap = if wo.z > 0.0 { eta } else { 1.0 / eta };
            let sin_t = wo.truncate().length() / etap;
            match refract(wo, etap) {
                Some(wi) => {
                    assert!(sin_t <= 1.0 + 1e-6, "refracted beyond the critical angle");
                    check_snell(wo, wi, eta);
                    let back = refract(wi, 1.0 / etap).expect("the reverse path exists");
                    // cos = sqrt(1 - sin^2) turns the ~1e-7 rounding of sin^2 into an error
                    // of ~1e-7 / cos, so the round trip is ill-conditioned near grazing.
                    let cond = eta.max(1.0 / eta).powi(2) / wo.z.abs().min(wi.z.abs());
                    let tol = 1e-5 + f32::EPSILON * cond;
                    assert!((back - wo).length() < tol, "refract back {back} != {wo}");
                }
                None => assert!(
                    sin_t >= 1.0 - 1e-6 && wo.z * (eta - 1.0) < 0.0,
                    "no refraction at sin_t = {sin_t} (critical sin {sin_critical})"
                ),
            }
        }
    }
}

/// From inside glass beyond the critical angle every sample reflects, even for uc -> 1, with
/// pdf 1 and weight 1 in both modes.
#[test]
fn total_internal_reflection() {
    let bsdf = Bsdf::Dielectric { eta: GLASS };
    let cos_critical = (1.0 - 1.0 / (GLASS * GLASS)).sqrt();
    let mut rng = Uniform::new(602);
    for _ in 0..20_000 {
        // wo inside, strictly beyond the critical angle: |cos| < cos_critical.
        let cos = -(cos_critical * 0.999) * rng.f32();
        let wo = dir(cos, 6.0 * rng.f32());
        if wo.z == 0.0 {
            continue;
        }
        assert_eq!(fresnel_dielectric(wo.z, GLASS), 1.0);
        assert!(refract(wo, 1.0 / GLASS).is_none());
        for uc in [0.0, rng.f32(), UC_TRANSMIT] {
            for mode in [Radiance, Importance] {
                let s = bsdf
                    .sample_local(wo, uc, rng.vec2(), mode)
                    .expect("TIR reflects");
                assert_eq!(s.wi, Vec3::new(-wo.x, -wo.y, wo.z), "TIR direction");
                assert_eq!(s.pdf, 1.0);
                assert_rel_eq(s.weight(s.wi.z).r, 1.0, 1e-5, "TIR weight");
            }
        }
    }
}

/// F is symmetric under reversing the path (F(cos_i) = F(-cos_t)), equals
/// ((eta - 1) / (eta + 1))^2 at normal incidence, vanishes for a matched index, tends to 1 at
/// grazing incidence, and agrees with the Fresnel equations evaluated in f64.
#[test]
fn fresnel_identities() {
    for eta in [GLASS, 1.33, 2.4, 1.0 / GLASS] {
        let normal = ((eta - 1.0) / (eta + 1.0)).powi(2);
        assert_rel_eq(fresnel_dielectric(1.0, eta), normal, 1e-5, "F(1)");
        assert_rel_eq(fresnel_dielectric(-1.0, eta), normal, 1e-5, "F(-1)");
        assert!(fresnel_dielectric(1e-6, eta) > 0.999, "F at grazing");
        for k in 1..=200 {
            let cos_i = k as f32 / 200.0;
            let fr = fresnel_dielectric(cos_i, eta);
            assert!((0.0..=1.0).contains(&fr));
            // Zero up to f32 rounding (cos_t = sqrt(1 - sin^2) is not exactly cos_i).
            assert!(
                fresnel_dielectric(cos_i, 1.0) < 1e-6,
                "F with matched index"
            );
            assert!(
                fresnel_dielectric(-cos_i, 1.0) < 1e-6,
                "F with matched index"
            );
            assert!(
                (f64::from(fr) - fresnel_reference(f64::from(cos_i), eta)).abs() < 1e-5,
                "F vs f64"
            );
            let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
            if sin2_t < 1.0 {
                let cos_t = (1.0 - sin2_t).sqrt();
                let back = fresnel_dielectric(-cos_t, eta);
                // The reverse evaluation recovers cos_i from cos_t through
                // sqrt(1 - eta^2 sin_t^2), which turns the f32 rounding of cos_t into an error
                // of ~eta^2 eps / cos_i in cos_i; scale it by the slope of F.
                let (c, h) = (f64::from(cos_i), 1e-4);
                let slope = (fresnel_reference((c + h).min(1.0), eta)
                    - fresnel_reference(c - h, eta))
                    / ((c + h).min(1.0) - (c - h));
                let tol =
                    1e-6 + slope.abs() * f64::from(eta.max(1.0 / eta).powi(2) * f32::EPSILON) / c;
                assert!(
                    f64::from(fr - back).abs() < tol,
                    "F({cos_i}) = {fr} but F(-{cos_t}) = {back} for eta {eta} (tol {tol})"
                );
            } else {
                assert_eq!(fr, 1.0, "TIR");
            }
        }
    }
}

/// Unpolarised Fresnel reflectance from the s and p amplitude coefficients, in f64, for light
/// arriving from outside (index 1) at an interface to index `eta` (Hecht, Optics, 4.42-4.43).
fn fresnel_reference(ci: f64, eta: f32) -> f64 {
    let (n1, n2) = (1.0, f64::from(eta));
    let sin2_t = (1.0 - ci * ci) * (n1 / n2) * (n1 / n2);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let ct = (1.0 - sin2_t).sqrt();
    let rs = (n1 * ci - n2 * ct) / (n1 * ci + n2 * ct);
    let rp = (n2 * ci - n1 * ct) / (n2 * ci + n1 * ct);
    0.5 * (rs * rs + rp * rp)
}

// ---------------------------------------------------------------------------------------------
// 6. Generalised reciprocity
// ---------------------------------------------------------------------------------------------

/// The diffuse BSDF is symmetric, natively and through a tilted frame in radiance mode.
#[test]
fn diffuse_is_reciprocal() {
    let bsdf = Bsdf::Diffuse {
        r: Rgb::new(0.1, 0.4, 0.7),
    };
    let sb = tilted(bsdf, test_ng(), 30f32.to_radians(), 0.0);
    let mut rng = Uniform::new(700);
    let mut nonzero = 0;
    for _ in 0..50_000 {
        let (a, b) = (rng.sphere(), rng.sphere());
        let (fab, fba) = (
            bsdf.eval_local(a, b, Radiance),
            bsdf.eval_local(b, a, Radiance),
        );
        assert_eq!(fab, fba, "diffuse f({a}, {b})");
        assert_eq!(bsdf.pdf_local(a, b) > 0.0, !fab.is_black());
        nonzero += usize::from(!fab.is_black());
        assert_eq!(sb.f(a, b, Radiance), sb.f(b, a, Radiance), "tilted f");
    }
    assert!(nonzero > 20_000, "only {nonzero} pairs on the same side");
}

/// The coefficient of a sampled delta lobe: f |cos wi| = weight * pdf, the fraction of the
/// carried quantity passed on along the lobe.
fn coefficient(s: &BsdfSample) -> f32 {
    s.f.r * s.wi.z.abs()
}

/// Generalised reciprocity of the smooth dielectric in coefficient form.
///
/// Write u and v for a pair of directions related by refraction (both pointing away from the
/// surface), eta_u and eta_v for the indices on their sides, and f_s(a -> b) for the physical
/// BTDF with light arriving along a and leaving along b. Veach (thesis, section 5.2) shows
///
/// ```text
///     f_s(v -> u) / eta_u^2 = f_s(u -> v) / eta_v^2.
/// ```
///
/// A delta lobe is f_s(v -> u) = k(u) delta(v - T(u)), the delta in projected solid angle of
/// the integration variable. The radiance-mode sampler integrates over wi = v for wo = u, so
/// it returns c_rad(u -> v) = k(u). Importance transport uses the adjoint f*(wo, wi) =
/// f_s(wo -> wi), integrated over wi: f_s(u -> v) = k(v) delta(u - T^-1(v)), and étendue
/// conservation eta_u^2 dsigma_perp(u) = eta_v^2 dsigma_perp(v) turns that delta into
/// (eta_u / eta_v)^2 delta(v - T(u)), so
///
/// ```text
///     c_imp(u -> v) = c_rad(v -> u) (eta_u / eta_v)^2                       (adjoint)
/// ```
///
/// Substituting both deltas into Veach's identity gives k(u) eta_v^4 = k(v) eta_u^4, which in
/// terms of the coefficients is
///
/// ```text
///     c_imp(u -> v) = c_imp(v -> u)                                         (symmetry)
///     c_rad(u -> v) = c_imp(u -> v) (eta_u / eta_v)^2                       (modes)
/// ```
///
/// Physically c_imp = 1 - F(u) = 1 - F(v) is the transmitted fraction of power, and radiance
/// leaving into the side of u is multiplied by (eta_u / eta_v)^2. Reflection (u -> mirror(u))
/// has coefficient F in both modes and is trivially symmetric.
#[test]
fn dielectric_generalised_reciprocity() {
    let mut rng = Uniform::new(701);
    let mut checked = 0;
    for eta in [GLASS, 1.33, 1.0 / GLASS] {
        let bsdf = Bsdf::Dielectric { eta };
        for _ in 0..20_000 {
            let u = rng.sphere();
            let sample = |w: Vec3, uc: f32, mode| {
                bsdf.sample_local(w, uc, Vec2::ZERO, mode).expect("sample")
            };
            let rad = sample(u, UC_TRANSMIT, Radiance);
            let v = rad.wi;
            // Skip total internal reflection and near-grazing pairs, where 1 - F varies too
            // fast with the direction for f32 rounding of v to keep 1e-4.
            if v.z * u.z > 0.0 || u.z.abs() < 0.05 || v.z.abs() < 0.05 {
                continue;
            }
            let imp = sample(u, UC_TRANSMIT, Importance);
            assert_eq!(imp.wi, v, "the refracted direction depends on the mode");
            let back_imp = sample(v, UC_TRANSMIT, Importance);
            let back_rad = sample(v, UC_TRANSMIT, Radiance);
            assert!(
                (back_imp.wi - u).length() < 2e-5,
                "refraction is not reversible"
            );
            assert!(back_imp.wi.z * v.z < 0.0 && back_rad.wi == back_imp.wi);

            let ratio = (eta_side(u, eta) / eta_side(v, eta)).powi(2);
            let (c_rad, c_imp) = (coefficient(&rad), coefficient(&imp));
            let (c_rad_back, c_imp_back) = (coefficient(&back_rad), coefficient(&back_imp));
            assert_rel_eq(c_imp, c_imp_back, 1e-4, "c_imp(u->v) vs c_imp(v->u)");
            assert_rel_eq(
                c_rad,
                c_imp * ratio,
                1e-4,
                "c_rad(u->v) vs c_imp(u->v) ratio",
            );
            assert_rel_eq(
                c_imp,
                c_rad_back * ratio,
                1e-4,
                "adjoint: c_imp vs c_rad(v->u)",
            );
            // Veach's identity itself, k(u) / eta_u^4 = k(v) / eta_v^4.
            let (eu, ev) = (eta_side(u, eta), eta_side(v, eta));
            assert_rel_eq(
                c_rad / eu.powi(4),
                c_rad_back / ev.powi(4),
                1e-4,
                "Veach 5.14",
            );

            // Reflection: coefficient F, identical in both modes.
            let refl_rad = sample(u, 0.0, Radiance);
            let refl_imp = sample(u, 0.0, Importance);
            let fr = fresnel_dielectric(u.z, eta);
            assert_rel_eq(coefficient(&refl_rad), fr, 1e-5, "reflection coefficient");
            assert_rel_eq(coefficient(&refl_imp), fr, 1e-5, "reflection coefficient");
            checked += 1;
        }
    }
    assert!(checked > 20_000, "only {checked} refraction pairs checked");
}

// ---------------------------------------------------------------------------------------------
// 7. Shading normals: the adjoint correction and light leaks
// ---------------------------------------------------------------------------------------------

/// Throughput with shading normals is reciprocal.
///
/// A path vertex x whose neighbours lie in directions a and b enters the path integral with
/// the geometric factors G, which carry the geometric cosines |a.ng| and |b.ng|. Traced from
/// the camera (wo = a, wi = b) the estimator multiplies by f_rad(a, b) |b.ns| instead, so the
/// vertex's factor relative to the path integral is f_rad(a, b) |b.ns| / |b.ng|; traced from a
/// light (wo = b, wi = a) it is f_imp(b, a) |a.ns| / |a.ng|. Both traversals must agree:
///
/// ```text
///     f_rad(a, b) |b.ns| / |b.ng| == f_imp(b, a) |a.ns| / |a.ng|.
/// ```
///
/// Veach's adjoint for shading normals (thesis eq. 5.20, pbrt-v3 `CorrectShadingNormal`) is
///
/// ```text
///     f_imp(wo, wi) = f_rad(wi, wo) |wo.ns| |wi.ng| / (|wo.ng| |wi.ns|),
/// ```
///
/// so with wo = b, wi = a the right-hand side is
/// f_rad(a, b) |b.ns| |a.ng| / (|b.ng| |a.ns|) * |a.ns| / |a.ng| = f_rad(a, b) |b.ns| / |b.ng|,
/// the left-hand side. Without the correction, or with it in both modes, the two sides differ
/// by the factor (|a.ns| |b.ng|) / (|a.ng| |b.ns|) or its inverse. (`SurfaceBsdf::f` evaluates
/// the local BSDF at (wo, wi) rather than (wi, wo); that is the same for the diffuse BSDF,
/// the only one with a non-delta lobe.)
#[test]
fn shading_normal_adjoint_is_reciprocal() {
    let bsdf = Bsdf::Diffuse {
        r: Rgb::new(0.8, 0.5, 0.2),
    };
    let mut rng = Uniform::new(800);
    let mut nonzero = 0;
    let mut corrected = 0;
    for (k, tilt) in [10f32, 35.0, 60.0].into_iter().enumerate() {
        let sb = tilted(bsdf, test_ng(), tilt.to_radians(), k as f32);
        let (ns, ng) = (sb.shading.n, sb.ng);
        for _ in 0..30_000 {
            let (a, b) = (rng.sphere(), rng.sphere());
            let lhs = sb.f(a, b, Radiance) * (b.dot(ns).abs() / b.dot(ng).abs());
            let rhs = sb.f(b, a, Importance) * (a.dot(ns).abs() / a.dot(ng).abs());
            assert_eq!(
                lhs.is_black(),
                rhs.is_black(),
                "support differs for {a}, {b}"
            );
            if lhs.is_black() {
                continue;
            }
            assert_rgb_rel_eq(lhs, rhs, 1e-4, "shading-normal throughput reciprocity");
            nonzero += 1;
            let f_rad = sb.f(b, a, Radiance);
            corrected += usize::from((f_rad.r - sb.f(b, a, Importance).r).abs() > 1e-3 * f_rad.r);
        }
    }
    assert!(nonzero > 20_000, "only {nonzero} non-zero pairs");
    assert!(
        corrected > nonzero / 2,
        "the importance correction is almost never applied"
    );
}

/// Scattering that is a reflection for one normal and a transmission for the other is
/// rejected: f = 0 and pdf = 0 in both modes, and sampling never produces it.
#[test]
fn shading_normal_light_leaks_are_rejected() {
    let ng = Vec3::Z;
    // Shading normal tilted 45 degrees towards +x; `dir_xz(deg)` is the direction in the xz
    // plane at `deg` degrees from +x towards +z, so ns = dir_xz(45).
    let dir_xz = |deg: f32| {
        let a = deg.to_radians();
        Vec3::new(a.cos(), 0.0, a.sin())
    };
    let sb_of = |bsdf| SurfaceBsdf {
        bsdf,
        shading: Frame::from_z(Vec3::new(1.0, 0.0, 1.0).normalize()),
        ng,
        one_sided: false,
    };
    let diffuse = sb_of(Bsdf::Diffuse { r: Rgb::ONE });
    let ns = diffuse.shading.n;
    let a = Vec3::Z;
    // Geometric transmission, shading reflection: the native diffuse BSDF would scatter here.
    let b = Vec3::new(1.0, 0.0, -0.2).normalize();
    assert!(a.dot(ng) * b.dot(ng) < 0.0 && a.dot(ns) * b.dot(ns) > 0.0);
    let (la, lb) = (diffuse.shading.to_local(a), diffuse.shading.to_local(b));
    assert!(!diffuse.bsdf.eval_local(la, lb, Radiance).is_black());
    // Geometric reflection, shading transmission.
    let c = Vec3::new(-1.0, 0.0, 0.2).normalize();
    assert!(a.dot(ng) * c.dot(ng) > 0.0 && a.dot(ns) * c.dot(ns) < 0.0);
    for (x, y) in [(a, b), (b, a), (a, c), (c, a)] {
        for mode in [Radiance, Importance] {
            assert!(diffuse.f(x, y, mode).is_black(), "leak: f({x}, {y}) != 0");
        }
        assert_eq!(diffuse.pdf(x, y), 0.0, "leak: pdf({x}, {y}) != 0");
    }

    // Sampled diffuse reflection never crosses the geometric surface.
    let mut rng = Uniform::new(801);
    let wo = Vec3::new(0.9, 0.0, 0.3).normalize();
    let mut rejected = 0;
    for _ in 0..100_000 {
        match diffuse.sample(wo, rng.f32(), rng.vec2(), Radiance) {
            Some(s) => assert!(s.wi.dot(ng) > 0.0, "diffuse sample leaked to {}", s.wi),
            None => rejected += 1,
        }
    }
    assert!(rejected > 0, "no sample fell below the geometric horizon");

    // A mirror reflection (about ns) that ends below the geometric surface is lost.
    let mirror = sb_of(Bsdf::Conductor {
        r: Rgb::ONE,
        fresnel: ConductorFresnel::One,
    });
    let wo = dir_xz(120.0);
    let lo = mirror.shading.to_local(wo);
    let reflected = mirror.shading.to_world(Vec3::new(-lo.x, -lo.y, lo.z));
    assert!(wo.dot(ng) > 0.0 && lo.z > 0.0 && reflected.dot(ng) < 0.0);
    assert!(mirror.sample(wo, 0.5, Vec2::ZERO, Radiance).is_none());

    // wo between the horizons (below ng, above ns): the refraction is a shading transmission
    // that stays below the geometric surface (a geometric reflection), and the reflection
    // about ns crosses the geometric surface; both are lost.
    let glass = sb_of(Bsdf::Dielectric { eta: GLASS });
    let wo = dir_xz(-30.0);
    let lo = glass.shading.to_local(wo);
    let lt = refract(lo, GLASS).expect("refracts");
    let transmitted = glass.shading.to_world(lt);
    let reflected = glass.shading.to_world(Vec3::new(-lo.x, -lo.y, lo.z));
    assert!(lo.z > 0.0 && lt.z < 0.0 && wo.dot(ng) < 0.0 && transmitted.dot(ng) < 0.0);
    assert!(reflected.dot(ng) > 0.0);
    // Seen from above both normals both lobes are kept.
    let above = dir_xz(60.0);
    for mode in [Radiance, Importance] {
        assert!(glass.sample(wo, UC_TRANSMIT, Vec2::ZERO, mode).is_none());
        assert!(glass.sample(wo, 0.0, Vec2::ZERO, mode).is_none());
        let t = glass.sample(above, UC_TRANSMIT, Vec2::ZERO, mode);
        assert!(t.is_some_and(|s| s.wi.dot(ng) < 0.0 && s.wi.dot(ns) < 0.0));
        let r = glass.sample(above, 0.0, Vec2::ZERO, mode);
        assert!(r.is_some_and(|s| s.wi.dot(ng) > 0.0 && s.wi.dot(ns) > 0.0));
    }
}
