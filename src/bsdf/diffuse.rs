//! Lambertian reflection, f = R / pi on both sides of the surface.

use super::generic::{SampleR, rgb};
use crate::autodiff::{Real, V3};
use crate::color::Rgb;
use crate::sampling::cosine_hemisphere_r;
use std::f64::consts::FRAC_1_PI;

/// f = r / pi where wo and wi are on the same side, else 0.
#[inline]
pub fn eval_r<T: Real>(r: Rgb, wo: V3<T>, wi: V3<T>) -> V3<T> {
    if wo.z * wi.z > T::c(0.0) {
        rgb::<T>(r) * T::c(FRAC_1_PI)
    } else {
        V3::splat(T::c(0.0))
    }
}

/// The cosine-weighted density |cos(wi)| / pi of [`sample_r`] on wo's side.
#[inline]
pub fn pdf_r<T: Real>(wo: V3<T>, wi: V3<T>) -> T {
    if wo.z * wi.z > T::c(0.0) {
        wi.z.abs() * T::c(FRAC_1_PI)
    } else {
        T::c(0.0)
    }
}

/// A cosine-weighted direction on wo's side (Malley's method).
#[inline]
pub fn sample_r<T: Real>(r: Rgb, wo: V3<T>, u: [T; 2]) -> Option<SampleR<T>> {
    let mut wi = cosine_hemisphere_r(u);
    if wo.z < T::c(0.0) {
        wi.z = -wi.z;
    }
    let pdf = wi.z.abs() * T::c(FRAC_1_PI);
    if pdf <= T::c(0.0) {
        return None;
    }
    Some(SampleR {
        wi,
        f: rgb::<T>(r) * T::c(FRAC_1_PI),
        pdf,
        delta: false,
    })
}
