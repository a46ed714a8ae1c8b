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
    /// Texture coordinates (glTF convention: v down the image), `TEXCOORD_0`.
    pub uv: Vec2,
    /// A second set (glTF `TEXCOORD_1`; zero where the mesh has none).
    pub uv1: Vec2,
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
            uv1: Vec2::ZERO,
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

    /// Whether the triangles form closed surfaces wound counter-clockwise seen from
    /// outside: after welding positions that agree to within 2⁻²⁰ of the mesh's extent
    /// (UV seams and poles repeat positions), every edge is crossed as often in one
    /// direction as in the other, and every connected part encloses a positive volume.
    /// Seen from outside such a mesh's bounding box, each back-facing triangle lies
    /// behind a front-facing one (unless the surface passes through itself and turns
    /// inside out), so the G-buffer pass may cull back faces without changing a pixel.
    /// Triangles that welding makes degenerate are ignored. `false` for an empty mesh,
    /// one that is open (a plane), or one wound the other way.
    pub fn is_closed_outward(&self) -> bool {
        let Some((lo, hi)) = self.bounds() else {
            return false;
        };
        let extent = (hi - lo).max_element();
        if self.indices.len() % 3 != 0 || extent <= 0.0 || !extent.is_finite() {
            return false;
        }
        let cell = f64::from(extent) / f64::from(1u32 << 20);
        // Welding and edge balancing by sorting rather than hashing: a million-triangle
        // mesh takes a fraction of a second.
        let mut keyed: Vec<([i64; 3], u32)> = self
            .vertices
            .iter()
            .enumerate()
            .map(|(i, v)| {
                let key = v
                    .position
                    .to_array()
                    .map(|c| (f64::from(c) / cell).round() as i64);
                (key, i as u32)
            })
            .collect();
        keyed.sort_unstable();
        let mut id_of_vertex = vec![0u32; self.vertices.len()];
        let mut welded = 0u32;
        for (k, &(key, vertex)) in keyed.iter().enumerate() {
            if k > 0 && keyed[k - 1].0 != key {
                welded += 1;
            }
            id_of_vertex[vertex as usize] = welded;
        }
        let welded = welded as usize + 1;
        // Each use of an undirected edge, +1 one way round and -1 the other.
        let mut uses: Vec<(u64, i32)> = Vec::with_capacity(self.indices.len());
        let mut parts = UnionFind::new(welded);
        let mut triangles = Vec::with_capacity(self.indices.len() / 3);
        for t in self.indices.chunks_exact(3) {
            let Some(&[a, b, c]) = t
                .iter()
                .map(|&i| id_of_vertex.get(i as usize).copied())
                .collect::<Option<Vec<u32>>>()
                .as_deref()
            else {
                return false; // an index past the vertices
            };
            if a == b || b == c || c == a {
                continue;
            }
            for (u, v) in [(a, b), (b, c), (c, a)] {
                let key = u64::from(u.min(v)) << 32 | u64::from(u.max(v));
                uses.push((key, if u < v { 1 } else { -1 }));
            }
            parts.join(a, b);
            parts.join(a, c);
            triangles.push((a, t));
        }
        uses.sort_unstable_by_key(|&(key, _)| key);
        let balanced = uses
            .chunk_by(|x, y| x.0 == y.0)
            .all(|edge| edge.iter().map(|&(_, s)| s).sum::<i32>() == 0);
        if triangles.is_empty() || !balanced {
            return false;
        }
        // Six times the signed volume of each part, about the box's centre.
        let centre = ((lo + hi) * 0.5).as_dvec3();
        let mut volume = vec![0.0f64; welded];
        let mut is_root = vec![false; welded];
        for (a, t) in triangles {
            let [p, q, r] =
                [t[0], t[1], t[2]].map(|i| self.vertices[i as usize].position.as_dvec3() - centre);
            let root = parts.root(a) as usize;
            volume[root] += p.dot(q.cross(r));
            is_root[root] = true;
        }
        volume
            .iter()
            .zip(&is_root)
            .all(|(&v, &part)| !part || v > 0.0)
    }

    /// Whether every vertex colour is white (in RGB: alpha multiplies nothing).
    pub fn is_white(&self) -> bool {
        self.vertices
            .iter()
            .all(|v| v.color.truncate() == Vec3::ONE)
    }

    /// The axis-aligned box of the vertices, `None` without vertices.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let first = self.vertices.first()?.position;
        Some(self.vertices.iter().fold((first, first), |(lo, hi), v| {
            (lo.min(v.position), hi.max(v.position))
        }))
    }
}

/// Disjoint sets of welded vertices (the connected parts of a mesh).
struct UnionFind {
    parent: Vec<u32>,
}

impl UnionFind {
    fn new(n: usize) -> Self {
        Self {
            parent: (0..n as u32).collect(),
        }
    }

    fn root(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let up = self.parent[self.parent[x as usize] as usize];
            self.parent[x as usize] = up;
            x = up;
        }
        x
    }

    fn join(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.root(a), self.root(b));
        self.parent[ra as usize] = rb;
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

    #[test]
    fn closed_outward_meshes_are_told_from_open_and_inverted_ones() {
        // Closed and outward: spheres (seams and poles weld), the cuboid, two disjoint
        // spheres in one mesh.
        for segments in [3, 16, 64] {
            assert!(Mesh::uv_sphere(segments, segments / 2 + 1).is_closed_outward());
        }
        let cube = Mesh::cuboid(Vec3::new(1.0, 2.0, 3.0));
        assert!(cube.is_closed_outward());
        let two = |second: &Mesh, shift: Vec3| {
            let mut m = Mesh::uv_sphere(16, 8);
            let base = m.vertices.len() as u32;
            m.vertices.extend(second.vertices.iter().map(|v| Vertex {
                position: v.position + shift,
                ..*v
            }));
            m.indices.extend(second.indices.iter().map(|i| i + base));
            m
        };
        assert!(two(&Mesh::uv_sphere(16, 8), Vec3::X * 3.0).is_closed_outward());

        // Open: the plane, a sphere missing one triangle, a sphere beside a plane.
        assert!(!Mesh::plane(2.0).is_closed_outward());
        let mut holed = Mesh::uv_sphere(16, 8);
        holed.indices.truncate(holed.indices.len() - 3);
        assert!(!holed.is_closed_outward());
        assert!(!two(&Mesh::plane(1.0), Vec3::X * 3.0).is_closed_outward());

        // Wound the other way (inside out), alone or beside an outward sphere (whose
        // volume is larger: the total is positive, one part's is not).
        let mut inverted = Mesh::uv_sphere(16, 8);
        for t in inverted.indices.chunks_exact_mut(3) {
            t.swap(1, 2);
        }
        assert!(!inverted.is_closed_outward());
        let small_inverted = Mesh {
            vertices: inverted
                .vertices
                .iter()
                .map(|v| Vertex {
                    position: v.position * 0.5,
                    ..*v
                })
                .collect(),
            ..inverted.clone()
        };
        assert!(!two(&small_inverted, Vec3::X * 3.0).is_closed_outward());

        // Inconsistently wound: one triangle of the cube flipped.
        let mut flipped = cube.clone();
        flipped.indices.swap(1, 2);
        assert!(!flipped.is_closed_outward());

        // Degenerate input.
        let empty = Mesh {
            name: "empty".into(),
            vertices: Vec::new(),
            indices: Vec::new(),
        };
        assert!(!empty.is_closed_outward());
        let mut out_of_range = Mesh::uv_sphere(8, 4);
        out_of_range.indices[0] = u32::MAX;
        assert!(!out_of_range.is_closed_outward());
    }
}
