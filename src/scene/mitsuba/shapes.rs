//! Mitsuba's built-in shapes (`rectangle`, `cube`, `disk`, `sphere`) as triangles in object
//! space, front faces counter-clockwise.

use crate::scene::mesh::Tri;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

fn quad(p: [Vec3; 4], n: Vec3, mat: u32, out: &mut Vec<Tri>) {
    let uv = [
        Vec2::new(0.0, 0.0),
        Vec2::new(1.0, 0.0),
        Vec2::new(1.0, 1.0),
        Vec2::new(0.0, 1.0),
    ];
    out.push((
        [p[0], p[1], p[2]],
        Some([n; 3]),
        Some([uv[0], uv[1], uv[2]]),
        mat,
    ));
    out.push((
        [p[0], p[2], p[3]],
        Some([n; 3]),
        Some([uv[0], uv[2], uv[3]]),
        mat,
    ));
}

/// Mitsuba's built-in shapes in object space, front faces counter-clockwise.
pub fn builtin(kind: &str, mat: u32, center: Vec3, radius: f32) -> Vec<Tri> {
    let mut t = Vec::new();
    let v = Vec3::new;
    match kind {
        "rectangle" => quad(
            [
                v(-1.0, -1.0, 0.0),
                v(1.0, -1.0, 0.0),
                v(1.0, 1.0, 0.0),
                v(-1.0, 1.0, 0.0),
            ],
            Vec3::Z,
            mat,
            &mut t,
        ),
        "cube" => {
            for axis in 0..3 {
                for sign in [-1.0f32, 1.0] {
                    let n =
                        Vec3::from_array(std::array::from_fn(
                            |i| if i == axis { sign } else { 0.0 },
                        ));
                    let (a, b) = (
                        Vec3::from_array(std::array::from_fn(|i| {
                            if i == (axis + 1) % 3 { 1.0 } else { 0.0 }
                        })),
                        Vec3::from_array(std::array::from_fn(|i| {
                            if i == (axis + 2) % 3 { 1.0 } else { 0.0 }
                        })),
                    );
                    let (a, b) = if sign > 0.0 { (a, b) } else { (b, a) };
                    quad([n - a - b, n + a - b, n + a + b, n - a + b], n, mat, &mut t);
                }
            }
        }
        "disk" => {
            let k = 64;
            for i in 0..k {
                let a0 = 2.0 * PI * i as f32 / k as f32;
                let a1 = 2.0 * PI * (i + 1) as f32 / k as f32;
                let (p0, p1) = (v(a0.cos(), a0.sin(), 0.0), v(a1.cos(), a1.sin(), 0.0));
                t.push(([Vec3::ZERO, p0, p1], Some([Vec3::Z; 3]), None, mat));
            }
        }
        "sphere" => {
            let (nl, nt) = (96, 48);
            let dir = |i: usize, j: usize| {
                let th = PI * i as f32 / nt as f32;
                let ph = 2.0 * PI * j as f32 / nl as f32;
                v(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos())
            };
            for i in 0..nt {
                for j in 0..nl {
                    let (a, b, c, d) = (dir(i, j), dir(i + 1, j), dir(i + 1, j + 1), dir(i, j + 1));
                    let mut push = |x: Vec3, y: Vec3, z: Vec3| {
                        if (y - x).cross(z - x).length_squared() > 0.0 {
                            t.push((
                                [
                                    center + x * radius,
                                    center + y * radius,
                                    center + z * radius,
                                ],
                                Some([x, y, z]),
                                None,
                                mat,
                            ));
                        }
                    };
                    push(a, b, c);
                    push(a, c, d);
                }
            }
        }
        _ => {}
    }
    t
}
