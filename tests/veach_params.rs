//! The parameter distributions of Veach's mutations (`mlt::veach::params`): the tables are
//! the thesis's, normalised over the lengths a path allows; samplers follow their own
//! probabilities (counts within 4.5 standard errors); the log-uniform densities integrate to
//! one; the mutation mixture parses, renormalises and switches off what cannot apply.

use mlt::veach::params::*;

/// Counts of `n` samples of `sample` over 1..=max against `prob`, within 4.5 binomial SE.
fn check_sampler(max: usize, prob: impl Fn(usize) -> f32, sample: impl Fn(f32) -> usize) {
    let n = 200_000;
    let mut counts = vec![0u32; max + 1];
    for i in 0..n {
        let u = (i as f32 + 0.5) / n as f32;
        // A fixed stratified sweep of u: the counts are then deterministic and the
        // tolerance only covers the discretisation (one count per boundary).
        counts[sample(u)] += 1;
    }
    for (k, &c) in counts.iter().enumerate().skip(1) {
        let p = f64::from(prob(k));
        let expect = p * n as f64;
        assert!(
            (f64::from(c) - expect).abs() <= 2.0,
            "length {k}: {c} samples, expected {expect}"
        );
    }
    assert_eq!(counts[0], 0);
}

#[test]
fn deletion_lengths_follow_the_thesis_table() {
    let pd = deletion_lengths(1).unwrap();
    assert_eq!(pd.prob(1), 1.0);
    let pd = deletion_lengths(2).unwrap();
    assert!((pd.prob(1) - 0.25 / 0.75).abs() < 1e-6 && (pd.prob(2) - 0.5 / 0.75).abs() < 1e-6);
    let pd = deletion_lengths(5).unwrap();
    let w = [0.25f32, 0.5, 0.125, 0.0625, 0.03125];
    let sum: f32 = w.iter().sum();
    for (k, wk) in w.iter().enumerate() {
        assert!((pd.prob(k + 1) - wk / sum).abs() < 1e-6, "pd1[{}]", k + 1);
    }
    assert_eq!(pd.prob(0), 0.0);
    assert_eq!(pd.prob(6), 0.0);
    check_sampler(5, |k| pd.prob(k), |u| pd.sample(u));
    assert!(deletion_lengths(0).is_none());
}

#[test]
fn addition_lengths_centre_on_the_deletion() {
    let pa = addition_lengths(3, 6).unwrap();
    let w = [0.05f32, 0.15, 0.5, 0.15, 0.05, 0.025];
    let sum: f32 = w.iter().sum();
    for (k, wk) in w.iter().enumerate() {
        assert!((pa.prob(k + 1) - wk / sum).abs() < 1e-6, "pa1[{}]", k + 1);
    }
    let total: f32 = (1..=6).map(|k| pa.prob(k)).sum();
    assert!((total - 1.0).abs() < 1e-6);
    check_sampler(6, |k| pa.prob(k), |u| pa.sample(u));
    // Truncated at the longest path: kd = 1 with room for 1 only.
    assert_eq!(addition_lengths(1, 1).unwrap().prob(1), 1.0);
}

#[test]
fn log_uniform_densities_integrate_to_one() {
    for d in [
        lens_radii(640, 480),
        MULTI_CHAIN_ANGLES,
        caustic_angles(640, 480, 1e-3, 2.0, 5.0),
    ] {
        assert!(d.lo < d.hi);
        assert_eq!(d.sample(0.0), d.lo);
        assert!((d.sample(1.0) - d.hi).abs() <= 1e-5 * d.hi);
        // Line density, by the midpoint rule in log x (dx = x d ln x).
        let (a, b) = (d.lo.ln() as f64, d.hi.ln() as f64);
        let n = 10_000;
        let (mut line, mut disk) = (0.0f64, 0.0f64);
        for i in 0..n {
            let t = a + (b - a) * (i as f64 + 0.5) / n as f64;
            let x = t.exp();
            let dx = x * (b - a) / n as f64;
            line += f64::from(d.pdf(x as f32)) * dx;
            disk += f64::from(d.pdf_disk(x as f32)) * 2.0 * std::f64::consts::PI * x * dx;
        }
        assert!((line - 1.0).abs() < 1e-3, "line {line}");
        assert!((disk - 1.0).abs() < 1e-3, "disk {disk}");
        // The median is the geometric mean of the bounds.
        let median = d.sample(0.5);
        assert!((median / (d.lo * d.hi).sqrt() - 1.0).abs() < 1e-4);
        assert_eq!(d.pdf(d.lo * 0.5), 0.0);
    }
    // 5% of the image area (Veach p. 354): pi r2^2 = 0.05 W H.
    let r = lens_radii(640, 480);
    assert!((std::f32::consts::PI * r.hi * r.hi / (0.05 * 640.0 * 480.0) - 1.0).abs() < 1e-5);
    assert_eq!(r.lo, 0.1);
}

#[test]
fn mutation_mix_parses_and_restricts() {
    // bidir 0.4, lens 0.2, caustic 0.2, multichain 0.1, lenssubpath 0.1, manifold 0.05,
    // normalised.
    let d = MutationMix::default();
    let want = [0.4f32, 0.2, 0.2, 0.1, 0.1, 0.0, 0.05].map(|p| p / 1.05);
    assert!(
        d.p.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-6),
        "{:?}",
        d.p
    );
    // The fused chain's mixture: the primary-sample step at its probability, the rest in
    // proportion; a probability outside [0, 1] is refused.
    let f = d.fused(0.5).unwrap();
    assert!((f.prob(Mutation::PrimarySample) - 0.5).abs() < 1e-6);
    assert!((f.prob(Mutation::Bidirectional) - 0.5 * 0.4 / 1.05).abs() < 1e-6);
    assert!((f.prob(Mutation::LensSubpath) - 0.5 * 0.1 / 1.05).abs() < 1e-6);
    let none = d.fused(0.0).unwrap();
    assert!(none.p.iter().zip(d.p).all(|(a, b)| (a - b).abs() < 1e-6));
    assert!(d.fused(1.5).is_err());
    let only = MutationMix::parse("pss=1").unwrap().fused(0.3).unwrap();
    assert_eq!(
        only.prob(Mutation::PrimarySample),
        1.0,
        "nothing else to share"
    );
    let m = MutationMix::parse("bidir=1, lens=1").unwrap();
    assert_eq!(m.prob(Mutation::Bidirectional), 0.5);
    assert_eq!(m.prob(Mutation::Caustic), 0.0);
    assert_eq!(m.sample(0.25), Mutation::Bidirectional);
    assert_eq!(m.sample(0.75), Mutation::Lens);
    assert_eq!(m.sample(0.999_999), Mutation::Lens);
    for (bad, what) in [
        ("bidir", "NAME=WEIGHT"),
        ("warp=1", "unknown mutation 'warp'"),
        ("lens=-1", ">= 0"),
        ("lens=x", "not a number"),
        ("lens=0", "weight 0"),
    ] {
        let e = MutationMix::parse(bad).unwrap_err().to_string();
        assert!(e.contains(what), "{bad}: {e}");
    }
    // A scene without delta BSDFs: lens, caustic and lens-subpath still apply (with zero
    // specular vertices), the multi-chain and manifold perturbations never do.
    let (r, off) = d
        .restricted(|m| m != Mutation::MultiChain && m != Mutation::Manifold)
        .unwrap();
    assert_eq!(off, vec!["multichain", "manifold"]);
    assert_eq!(r.prob(Mutation::MultiChain), 0.0);
    assert!((r.prob(Mutation::Bidirectional) - 0.4 / 0.9).abs() < 1e-6);
    let total: f32 = Mutation::ALL.iter().map(|&m| r.prob(m)).sum();
    assert!((total - 1.0).abs() < 1e-6);
    check_sampler(
        5,
        |k| r.prob(Mutation::ALL[k - 1]),
        |u| {
            1 + Mutation::ALL
                .iter()
                .position(|&m| m == r.sample(u))
                .unwrap()
        },
    );
    assert!(
        MutationMix::parse("multichain=1")
            .unwrap()
            .restricted(|m| m != Mutation::MultiChain)
            .is_err()
    );
}
