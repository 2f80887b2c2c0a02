//! The immutable scene: triangles, materials, textures, lights, camera and BVH, shared by
//! `&` between render threads. All geometry is stored at the canonical scale chosen by
//! [`builder::SceneBuilder`]; radiance is scale-invariant, so images do not depend on it.

pub mod builder;
pub mod bvh;
pub mod differential;
pub mod mesh;
pub mod mitsuba;
mod obj;
mod ply;
pub mod source;
pub mod toml;

use crate::autodiff::{Real, V3};
use crate::bsdf::SurfaceBsdf;
use crate::camera::{Camera, CameraDesc};
use crate::filter::FilterKind;
use crate::geometry::{Frame, Ray, SpawnPoint, gamma};
use crate::light::LightSet;
use crate::material::Material;
use crate::texture::Bitmap;
use bvh::{Bvh, Hit};
use glam::{Vec2, Vec3};

/// The bounce cap that stands for "unlimited": Mitsuba's `max_depth` -1 (unlimited path
/// edges) imports as this many bounces, and deeper Mitsuba depths are capped at it. Paths of
/// 64 bounces carry no visible energy in any scene we render, and the modes that allocate
/// per depth (`mmlt`, bdpt's strategy images) stay bounded; the settings' default cap is the
/// same number.
pub const UNLIMITED_DEPTH: u32 = 64;

/// Shading attributes of one triangle.
#[derive(Clone, Copy, Debug)]
pub struct TriangleAttr {
    pub normals: Option<[Vec3; 3]>,
    pub uvs: Option<[Vec2; 3]>,
    pub material: u32,
    /// Index into the light set, or `u32::MAX`.
    pub light: u32,
}

/// Render settings a scene file may give; the command line overrides them.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderDefaults {
    /// Maximum number of bounces (path edges - 1).
    pub max_depth: u32,
    pub spp: u32,
    pub filter: FilterKind,
    /// Where `max_depth` came from, when it was converted (for `mlt info`).
    pub max_depth_note: Option<String>,
}

impl Default for RenderDefaults {
    fn default() -> Self {
        Self {
            max_depth: 10,
            spp: 16,
            filter: FilterKind::Box,
            max_depth_note: None,
        }
    }
}

/// The integrator a scene file asks for, as one of our render modes. The command line's
/// mode overrides it.
///
/// Mitsuba's integrator types map by what they compute on surfaces: `path`, and `volpath` /
/// `volpath_simple` (which are `path` where there is no participating medium, and we have
/// none) -> [`Pt`](Self::Pt); `bdpt` -> [`Bdpt`](Self::Bdpt); `pssmlt` (Mitsuba 0.6) ->
/// [`Pssmlt`](Self::Pssmlt); `mlt` (Mitsuba 0.6's Veach-Guibas MLT) -> [`Veach`](Self::Veach).
/// Any other type (`direct`, `aov`, a plugin such as `path_guiding_integrator`) computes
/// something none of our modes does: the scene then requests none, without a warning (a
/// research scene often names an integrator of its own experiment), and
/// [`Scene::integrator_name`] still says what it named.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum SceneIntegrator {
    Pt,
    Bdpt,
    Pssmlt,
    /// Only a native scene can ask for it (Mitsuba has no multiplexed MLT).
    Mmlt,
    Veach,
}

impl SceneIntegrator {
    /// Every integrator, in the order of [`SceneIntegrator::mode_name`]'s names in messages.
    pub const ALL: [SceneIntegrator; 5] =
        [Self::Pt, Self::Bdpt, Self::Pssmlt, Self::Mmlt, Self::Veach];

    /// Our render mode's name: "pt", "bdpt", "pssmlt" or "veach".
    pub fn mode_name(self) -> &'static str {
        match self {
            Self::Pt => "pt",
            Self::Bdpt => "bdpt",
            Self::Pssmlt => "pssmlt",
            Self::Mmlt => "mmlt",
            Self::Veach => "veach",
        }
    }

    /// The integrator of mode name `name` (as [`SceneIntegrator::mode_name`] gives them).
    pub fn from_mode_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|i| i.mode_name() == name)
    }

    /// The counterpart of Mitsuba integrator type `kind` (see the type's documentation).
    pub fn from_mitsuba(kind: &str) -> Option<Self> {
        match kind {
            "path" | "volpath" | "volpath_simple" => Some(Self::Pt),
            "bdpt" => Some(Self::Bdpt),
            "pssmlt" => Some(Self::Pssmlt),
            "mlt" => Some(Self::Veach),
            _ => None,
        }
    }
}

/// What a scene contains, so that integrators skip what it lacks.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Features {
    pub textures: bool,
    /// Some material is a Dirac delta (smooth mirror, conductor or glass).
    pub specular: bool,
    /// Some material is a rough microfacet conductor or dielectric.
    pub glossy: bool,
    pub thin_lens: bool,
    pub shading_normals: bool,
}

/// A surface point hit by a ray.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit {
    pub p: Vec3,
    pub p_err: Vec3,
    /// Geometric normal of the front (counter-clockwise) side.
    pub ng: Vec3,
    /// Shading normal, in the hemisphere of `ng`.
    pub ns: Vec3,
    pub uv: Vec2,
    pub tri: u32,
    pub material: u32,
    pub light: Option<u32>,
    pub t: f32,
}

impl SurfaceHit {
    pub fn spawn_point(&self) -> SpawnPoint {
        SpawnPoint {
            p: self.p,
            p_err: self.p_err,
            ng: self.ng,
        }
    }
}

pub struct Scene {
    pub positions: Vec<[Vec3; 3]>,
    pub attrs: Vec<TriangleAttr>,
    pub materials: Vec<Material>,
    pub textures: Vec<Bitmap>,
    pub lights: LightSet,
    pub camera: Camera,
    pub camera_desc: CameraDesc,
    pub bvh: Bvh,
    pub defaults: RenderDefaults,
    pub features: Features,
    /// World units to internal units (a power of two).
    pub scale: f32,
    /// Where the scene came from (a path, or "built-in").
    pub name: String,
    /// The integrator the scene file asks for, if it names one of ours.
    pub integrator: Option<SceneIntegrator>,
    /// The scene's own name for its integrator where that is not our mode name (a Mitsuba
    /// integrator type), also when it maps to none of ours.
    pub integrator_name: Option<String>,
    /// Every file the loader read (the scene file, meshes, MTL files, textures), in the
    /// order read, each once, as the scene file named it: what the scene depends on, for a
    /// cache key. A scene from built-in files lists their names.
    pub inputs: Vec<std::path::PathBuf>,
}

impl Scene {
    pub fn intersect(&self, ray: &Ray) -> Option<SurfaceHit> {
        self.bvh.intersect(ray).map(|h| self.surface_hit(&h))
    }

    pub fn occluded(&self, ray: &Ray) -> bool {
        self.bvh.occluded(ray)
    }

    /// Mutual visibility of two points (shadow ray between their robust offsets).
    pub fn visible(&self, a: &SpawnPoint, b: &SpawnPoint) -> bool {
        match a.spawn_to(b) {
            Some(r) => !self.occluded(&r),
            None => false,
        }
    }

    /// Position from barycentrics with pbrt-v4's error bound gamma(7) * sum |b_i p_i|.
    ///
    /// Reads the triangle's BVH-ordered record (positions, geometric normal, material,
    /// light), which the triangle test has just loaded, rather than `positions` and `attrs`,
    /// which would be two more cache misses per hit; only triangles with vertex normals or
    /// uvs read `attrs` as well.
    pub fn surface_hit(&self, h: &Hit) -> SurfaceHit {
        let r = self.bvh.record(h.id);
        let p = r.positions();
        let shading = r.shaded().then(|| &self.attrs[h.tri as usize]);
        let [b0, b1, b2] = h.b;
        let pos = p[0] * b0 + p[1] * b1 + p[2] * b2;
        let p_err = ((p[0] * b0).abs() + (p[1] * b1).abs() + (p[2] * b2).abs()) * gamma(7);
        let ng = r.ng;
        let normals = shading.and_then(|s| s.normals.as_ref());
        let ns = shading_normal_r(normals, h.b, ng).vec3();
        let uv = match shading.and_then(|s| s.uvs) {
            Some(t) => t[0] * b0 + t[1] * b1 + t[2] * b2,
            None => Vec2::new(b1, b2),
        };
        SurfaceHit {
            p: pos,
            p_err,
            ng,
            ns,
            uv,
            tri: h.tri,
            material: r.material(),
            light: r.light(),
            t: h.t,
        }
    }

    pub fn material(&self, hit: &SurfaceHit) -> &Material {
        &self.materials[hit.material as usize]
    }

    /// The BSDF at a hit, placed in its shading frame.
    pub fn bsdf(&self, hit: &SurfaceHit) -> SurfaceBsdf {
        let m = self.material(hit);
        let bsdf = m.bsdf(hit.uv, &self.textures);
        // Dielectrics separate two media and are two-sided by nature.
        let one_sided = !m.two_sided && !bsdf.transmits();
        let shading = if bsdf.is_anisotropic() {
            self.uv_frame(hit).unwrap_or_else(|| Frame::from_z(hit.ns))
        } else {
            Frame::from_z(hit.ns)
        };
        SurfaceBsdf {
            bsdf,
            shading,
            ng: hit.ng,
            one_sided,
        }
    }

    /// The shading frame with its first axis along dp/du (projected into the shading
    /// plane), so that anisotropic roughness follows the texture parametrisation as in pbrt;
    /// `None` without uvs or for a degenerate parametrisation.
    fn uv_frame(&self, hit: &SurfaceHit) -> Option<Frame> {
        let dpdu = self.uv_dpdu(hit.tri)?;
        let n = hit.ns;
        let s = (dpdu - n * n.dot(dpdu)).try_normalize()?;
        Some(Frame {
            s,
            t: n.cross(s),
            n,
        })
    }

    /// dp/du of triangle `tri` in its texture parametrisation (constant over the triangle),
    /// `None` without uvs or for a degenerate parametrisation.
    pub fn uv_dpdu(&self, tri: u32) -> Option<Vec3> {
        let p = &self.positions[tri as usize];
        let t = self.attrs[tri as usize].uvs?;
        let (du1, dv1) = (t[1].x - t[0].x, t[1].y - t[0].y);
        let (du2, dv2) = (t[2].x - t[0].x, t[2].y - t[0].y);
        let det = du1 * dv2 - dv1 * du2;
        if det.abs() < 1e-12 {
            return None;
        }
        Some(((p[1] - p[0]) * dv2 - (p[2] - p[0]) * dv1) / det)
    }

    /// Change the image size, keeping the vertical field of view.
    pub fn set_resolution(&mut self, width: u32, height: u32) {
        self.camera_desc.width = width;
        self.camera_desc.height = height;
        self.camera = Camera::new(&self.camera_desc, self.scale);
    }

    pub fn triangle_count(&self) -> usize {
        self.positions.len()
    }
}

/// The shading normal at barycentrics `b` of a triangle with vertex normals `normals` and
/// geometric normal `ng`: the normals interpolated and normalised (`ng` where that fails),
/// turned to `ng`'s side. Over any [`Real`]: the renderer's hits at f32, the replay's
/// (`pssmlt::replay`) over the scalar it differentiates.
#[inline]
pub fn shading_normal_r<T: Real>(normals: Option<&[Vec3; 3]>, b: [T; 3], ng: Vec3) -> V3<T> {
    let g = V3::from_vec3(ng);
    let mut ns = match normals {
        Some(n) => {
            let n = n.map(V3::<T>::from_vec3);
            (n[0] * b[0] + n[1] * b[1] + n[2] * b[2])
                .try_normalize()
                .unwrap_or(g)
        }
        None => g,
    };
    if ns.dot(g) < T::c(0.0) {
        ns = -ns;
    }
    ns
}
