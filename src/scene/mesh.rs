//! Indexed triangle meshes and the built-in primitives.

use glam::{Vec2, Vec3, Vec4};
use std::f32::consts::{PI, TAU};

/// A vertex: position and unit normal, in the mesh's object space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vertex {
    /// Object-space position.
    pub position: Vec3,
    /// Object-space unit normal.
    pub normal: Vec3,
    /// Object-space tangent (xyz, w = ±1 handedness of the bitangent n × t), the x
    /// axis of anisotropic materials; zero where the mesh has none.
    pub tangent: Vec4,
    /// Texture coordinates (glTF convention: v down the image).
    pub uv: Vec2,
    /// Linear RGBA vertex colour, multiplying the base colour (white where none).
    pub color: Vec4,
}

impl Vertex {
    /// A vertex with no tangent, uv (0, 0) and white colour.
    pub fn new(position: Vec3, normal: Vec3) -> Self {
        Self {
            position,
            normal,
            tangent: Vec4::ZERO,
            uv: Vec2::ZERO,
            color: Vec4::ONE,
        }
    }
}

/// An indexed triangle list; triangles are counter-clockwise seen from outside.
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    /// For messages and Vulkan object names.
    pub name: String,
    /// Vertices.
    pub vertices: Vec<Vertex>,
    /// Three indices per triangle.
    pub indices: Vec<u32>,
}

impl Mesh {
    /// A unit-radius sphere around the origin with `segments` around the axis (≥ 3) and
    /// `rings` from pole to pole (≥ 2).
    pub fn uv_sphere(segments: u32, rings: u32) -> Self {
        let (segments, rings) = (segments.max(3), rings.max(2));
        let mut vertices = Vec::with_capacity(((segments + 1) * (rings + 1)) as usize);
        for r in 0..=rings {
            let phi = PI * r as f32 / rings as f32; // from +y down
            for s in 0..=segments {
                let theta = TAU * s as f32 / segments as f32;
                let n = Vec3::new(phi.sin() * theta.cos(), phi.cos(), -phi.sin() * theta.sin());
                // ∂n/∂θ: along the parallels, in the direction of increasing θ.
                let t = Vec3::new(-theta.sin(), 0.0, -theta.cos());
                vertices.push(Vertex {
                    tangent: t.extend(1.0),
                    uv: Vec2::new(s as f32 / segments as f32, r as f32 / rings as f32),
                    ..Vertex::new(n, n)
                });
            }
        }
        let mut indices = Vec::with_capacity((segments * rings * 6) as usize);
        let row = segments + 1;
        for r in 0..rings {
            for s in 0..segments {
                let a = r * row + s;
                let b = a + row;
                // Skip the degenerate triangles at the poles.
                if r != 0 {
                    indices.extend_from_slice(&[a, b, a + 1]);
                }
                if r != rings - 1 {
                    indices.extend_from_slice(&[a + 1, b, b + 1]);
                }
            }
        }
        Self {
            name: "sphere".into(),
            vertices,
            indices,
        }
    }

    /// A square in the xz-plane, side `size`, centred on the origin, normal +y.
    pub fn plane(size: f32) -> Self {
        let h = size * 0.5;
        let n = Vec3::Y;
        let vertices = [(-h, h), (h, h), (h, -h), (-h, -h)]
            .into_iter()
            .map(|(x, z)| Vertex {
                tangent: Vec4::new(1.0, 0.0, 0.0, 1.0),
                uv: Vec2::new(x / size + 0.5, z / size + 0.5),
                ..Vertex::new(Vec3::new(x, 0.0, z), n)
            })
            .collect();
        Self {
            name: "plane".into(),
            vertices,
            indices: vec![0, 1, 2, 0, 2, 3],
        }
    }

    /// An axis-aligned box with the given half extents, flat-shaded (24 vertices).
    pub fn cuboid(half: Vec3) -> Self {
        let mut vertices = Vec::with_capacity(24);
        let mut indices = Vec::with_capacity(36);
        for axis in 0..3 {
            for sign in [-1.0f32, 1.0] {
                let mut n = Vec3::ZERO;
                n[axis] = sign;
                // u × v = n keeps each face counter-clockwise seen from outside.
                let u_axis = (axis + 1) % 3;
                let mut u = Vec3::ZERO;
                u[u_axis] = 1.0;
                let v = n.cross(u);
                let base = vertices.len() as u32;
                for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                    let p = (n + u * a + v * b) * half;
                    vertices.push(Vertex {
                        tangent: u.extend(1.0),
                        uv: Vec2::new(0.5 + 0.5 * a, 0.5 - 0.5 * b),
                        ..Vertex::new(p, n)
                    });
                }
                indices.extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
            }
        }
        Self {
            name: "box".into(),
            vertices,
            indices,
        }
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_outward_ccw(mesh: &Mesh) {
        assert_eq!(mesh.indices.len() % 3, 0);
        for t in mesh.indices.chunks(3) {
            let [a, b, c] = [0, 1, 2].map(|i| mesh.vertices[t[i] as usize]);
            let face = (b.position - a.position).cross(c.position - a.position);
            assert!(
                face.length() > 0.0,
                "{}: degenerate triangle {t:?}",
                mesh.name
            );
            let avg_n = a.normal + b.normal + c.normal;
            assert!(
                face.dot(avg_n) > 0.0,
                "{}: triangle {t:?} winds against its normals",
                mesh.name
            );
        }
        for v in &mesh.vertices {
            assert!((v.normal.length() - 1.0).abs() < 1e-5);
            let t = v.tangent.truncate();
            assert!(
                (t.length() - 1.0).abs() < 1e-5,
                "{}: tangent {t}",
                mesh.name
            );
            assert!(
                t.dot(v.normal).abs() < 1e-5,
                "{}: tangent not ⟂ normal",
                mesh.name
            );
        }
    }

    #[test]
    fn primitives_are_closed_ccw_and_unit_normal() {
        let sphere = Mesh::uv_sphere(16, 8);
        check_outward_ccw(&sphere);
        assert_eq!(sphere.triangle_count(), 16 * 8 * 2 - 2 * 16);
        for v in &sphere.vertices {
            assert!((v.position.length() - 1.0).abs() < 1e-5);
        }
        check_outward_ccw(&Mesh::plane(2.0));
        let cube = Mesh::cuboid(Vec3::new(1.0, 2.0, 3.0));
        check_outward_ccw(&cube);
        assert_eq!(cube.triangle_count(), 12);
        let max = cube
            .vertices
            .iter()
            .fold(Vec3::ZERO, |m, v| m.max(v.position.abs()));
        assert_eq!(max, Vec3::new(1.0, 2.0, 3.0));
    }
}
