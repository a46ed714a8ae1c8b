//! The surfaces the G-buffer pass should write, on the CPU: each pixel's ray cast
//! against every triangle (fine for the small generated scenes of the tests), the
//! nearest hit that the material's alpha keeps, its attributes interpolated, and its
//! material's maps sampled as Vulkan samples them ([`super::texture`]) with the level
//! of detail of the texture coordinates' differences to the next pixel's ray.

use super::texture::MipChain;
use crate::scene::{AlphaMode, Map, Material, Scene};
use glam::{DMat4, DVec2, DVec3, DVec4};
use std::collections::HashMap;

/// One pixel's surface as the reference computes it.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceSample {
    /// Index into the scene's objects.
    pub object: usize,
    /// Index into the scene's materials.
    pub material: usize,
    /// World position of the hit.
    pub position: DVec3,
    /// The shading normal: mapped, flipped for back faces.
    pub normal: DVec3,
    /// Vertex colour × base-colour texture (rgb) and the ambient occlusion (a).
    pub albedo: [f64; 4],
    /// Roughness and metallic where the material has a metallic-roughness map.
    pub pbr: Option<[f64; 2]>,
    /// The emissive map's sample where the material has one.
    pub emissive: Option<[f64; 3]>,
    /// Coverage: vertex alpha × base-colour alpha × opacity.
    pub alpha: f64,
    /// Whether the ray met the triangle's front.
    pub front: bool,
    /// The 4-neighbours' rays meet another object or none: rasterisation may decide
    /// this pixel either way.
    pub edge: bool,
}

/// The reference's surfaces of `scene` seen at `width`×`height`, row-major.
pub fn surfaces(scene: &Scene, width: u32, height: u32) -> Vec<Option<SurfaceSample>> {
    let caster = Caster::new(scene, width, height);
    let n = (width * height) as usize;
    let hits: Vec<Option<SurfaceSample>> = (0..n)
        .map(|i| caster.shade((i as u32 % width) as f64, (i as u32 / width) as f64))
        .collect();
    let object = |x: i64, y: i64| {
        if x < 0 || y < 0 || x >= width as i64 || y >= height as i64 {
            return None;
        }
        hits[(y * width as i64 + x) as usize].map(|h| h.object)
    };
    let mut out = hits.clone();
    for (i, h) in out.iter_mut().enumerate() {
        if let Some(h) = h {
            let (x, y) = ((i as u32 % width) as i64, (i as u32 / width) as i64);
            h.edge = [(1, 0), (-1, 0), (0, 1), (0, -1)]
                .iter()
                .any(|(dx, dy)| object(x + dx, y + dy) != Some(h.object));
        }
    }
    out
}

struct Triangle {
    object: usize,
    corners: [usize; 3],
    mesh: usize,
    p: [DVec3; 3],
}

struct Caster<'s> {
    scene: &'s Scene,
    triangles: Vec<Triangle>,
    inverse: DMat4,
    width: f64,
    height: f64,
    chains: HashMap<(usize, bool), MipChain>,
}

impl<'s> Caster<'s> {
    fn new(scene: &'s Scene, width: u32, height: u32) -> Self {
        let mut triangles = Vec::new();
        for (o, obj) in scene.objects.iter().enumerate() {
            let mesh = &scene.meshes[obj.mesh];
            let m = obj.transform.as_dmat4();
            for t in mesh.indices.chunks_exact(3) {
                let corners = [t[0] as usize, t[1] as usize, t[2] as usize];
                let p = corners.map(|i| m.transform_point3(mesh.vertices[i].position.as_dvec3()));
                triangles.push(Triangle {
                    object: o,
                    corners,
                    mesh: obj.mesh,
                    p,
                });
            }
        }
        let mut chains = HashMap::new();
        for m in &scene.materials {
            for (map, srgb) in m.maps().into_iter().flatten() {
                chains
                    .entry((map.texture, srgb))
                    .or_insert_with(|| MipChain::new(&scene.textures[map.texture], srgb));
            }
        }
        let aspect = width as f32 / height as f32;
        Self {
            scene,
            triangles,
            inverse: scene.camera.view_proj(aspect).as_dmat4().inverse(),
            width: width as f64,
            height: height as f64,
            chains,
        }
    }

    /// The ray through the image point (x, y) (pixel centres at + 0.5).
    fn ray(&self, x: f64, y: f64) -> (DVec3, DVec3) {
        let ndc = DVec2::new(2.0 * x / self.width - 1.0, 2.0 * y / self.height - 1.0);
        let near = self.inverse * DVec4::new(ndc.x, ndc.y, 0.0, 1.0);
        let far = self.inverse * DVec4::new(ndc.x, ndc.y, 1.0, 1.0);
        let (a, b) = (near.truncate() / near.w, far.truncate() / far.w);
        (a, (b - a).normalize())
    }

    fn shade(&self, x: f64, y: f64) -> Option<SurfaceSample> {
        let (o, d) = self.ray(x + 0.5, y + 0.5);
        let mut hits: Vec<(f64, usize, DVec3)> = self
            .triangles
            .iter()
            .enumerate()
            .filter_map(|(i, t)| {
                let (s, bary) = plane_hit(t, o, d)?;
                let inside = bary.min_element() >= 0.0;
                (inside && s > 0.0).then_some((s, i, bary))
            })
            .collect();
        hits.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (_, i, bary) in hits {
            let t = &self.triangles[i];
            let obj = &self.scene.objects[t.object];
            let m = &self.scene.materials[obj.material];
            let n = (t.p[1] - t.p[0]).cross(t.p[2] - t.p[0]);
            let front = n.dot(d) < 0.0;
            let mirrored = glam::Mat3::from_mat4(obj.transform).determinant() < 0.0;
            if !front && !m.double_sided && !mirrored {
                continue; // culled
            }
            // The neighbouring pixels' rays on the same triangle's plane.
            let beside = |dx: f64, dy: f64| {
                let (o, d) = self.ray(x + 0.5 + dx, y + 0.5 + dy);
                plane_hit(t, o, d).map_or(bary, |(_, b)| b)
            };
            let (bx, by) = (beside(1.0, 0.0), beside(0.0, 1.0));
            if let Some(s) = self.surface(t, m, obj.material, bary, bx, by, front, x, y) {
                return Some(s);
            }
        }
        None
    }

    /// `map` sampled (its texels `srgb`-encoded or not) at `uvs[set]` (the
    /// coordinates of set 0 and 1 at the pixel and the next ones along x and y).
    fn sample(&self, map: &Map, srgb: bool, uvs: &[[DVec2; 3]; 2]) -> [f64; 4] {
        let s = &map.sampling;
        let tr = s.transform.rows().map(|r| r.map(|c| c as f64));
        let apply = |p: DVec2| {
            DVec2::new(
                tr[0][0] * p.x + tr[0][1] * p.y + tr[0][2],
                tr[1][0] * p.x + tr[1][1] * p.y + tr[1][2],
            )
        };
        let [at, next_x, next_y] = uvs[usize::from(s.tex_coord == 1)].map(apply);
        let chain = &self.chains[&(map.texture, srgb)];
        chain.sample(&s.sampler, at, chain.lod(next_x - at, next_y - at))
    }

    /// The surface at barycentrics `b` of `t` (`bx`, `by`: the next pixels'), or
    /// `None` where the alpha cuts it out.
    #[allow(clippy::too_many_arguments)]
    fn surface(
        &self,
        t: &Triangle,
        m: &Material,
        material: usize,
        b: DVec3,
        bx: DVec3,
        by: DVec3,
        front: bool,
        x: f64,
        y: f64,
    ) -> Option<SurfaceSample> {
        let obj = &self.scene.objects[t.object];
        let mesh = &self.scene.meshes[t.mesh];
        let v = t.corners.map(|i| mesh.vertices[i]);
        let lerp2 = |b: DVec3, f: &dyn Fn(&crate::scene::Vertex) -> glam::Vec2| {
            f(&v[0]).as_dvec2() * b.x + f(&v[1]).as_dvec2() * b.y + f(&v[2]).as_dvec2() * b.z
        };
        let lerp4 = |b: DVec3, f: &dyn Fn(&crate::scene::Vertex) -> glam::Vec4| {
            f(&v[0]).as_dvec4() * b.x + f(&v[1]).as_dvec4() * b.y + f(&v[2]).as_dvec4() * b.z
        };
        // Each set's texture coordinates at this pixel and the next ones.
        let sets: [fn(&crate::scene::Vertex) -> glam::Vec2; 2] = [|v| v.uv, |v| v.uv1];
        let uvs = sets.map(|f| [b, bx, by].map(|b| lerp2(b, &f)));
        let sample = |map: &Map, srgb: bool| self.sample(map, srgb, &uvs);
        let color = lerp4(b, &|v| v.color);
        let maps = m.maps();
        let one = [1.0; 4];
        let base = maps[0].map_or(one, |(map, srgb)| sample(&map, srgb));
        let albedo: [f64; 4] = std::array::from_fn(|c| color[c] * base[c]);
        let alpha = albedo[3] * m.opacity as f64;
        if !keeps(m.alpha_mode, alpha, x as u32, y as u32) {
            return None;
        }
        let model = obj.transform.as_dmat4();
        let normal_matrix = glam::DMat3::from_mat4(model).inverse().transpose();
        let side = if front { 1.0 } else { -1.0 };
        let n = (normal_matrix * lerp4(b, &|v| v.normal.extend(0.0)).truncate()).normalize() * side;
        let tangent = lerp4(b, &|v| v.tangent);
        let normal = maps[2].map_or(n, |(map, _)| {
            let t = glam::DMat3::from_mat4(model) * tangent.truncate() * side;
            let texel = sample(&map, false);
            mapped_normal(n, t.extend(tangent.w), texel, m.normal_scale as f64)
        });
        let occlusion = maps[3].map_or(1.0, |(map, srgb)| {
            1.0 + m.occlusion_strength as f64 * (sample(&map, srgb)[0] - 1.0)
        });
        let pbr = maps[1].map(|(map, srgb)| {
            let s = sample(&map, srgb);
            [m.roughness as f64 * s[1], m.metallic as f64 * s[2]]
        });
        let emissive = maps[4].map(|(map, srgb)| {
            let s = sample(&map, srgb);
            [s[0], s[1], s[2]]
        });
        let position = t.p[0] * b.x + t.p[1] * b.y + t.p[2] * b.z;
        Some(SurfaceSample {
            object: t.object,
            material,
            position,
            normal,
            albedo: [albedo[0], albedo[1], albedo[2], occlusion],
            pbr,
            emissive,
            alpha,
            front,
            edge: false,
        })
    }
}

/// Whether a surface of coverage `alpha` is kept at pixel (x, y) under `mode`.
fn keeps(mode: AlphaMode, alpha: f64, x: u32, y: u32) -> bool {
    match mode {
        AlphaMode::Opaque => true,
        AlphaMode::Mask { cutoff } => alpha >= cutoff as f64,
        AlphaMode::Blend => alpha > dither_threshold(x, y),
    }
}

/// Normal `n` mapped by the tangent-space `texel` (x and y scaled by `scale`) in the
/// frame of world tangent `tangent` (w: handedness) made orthogonal to n; n itself
/// where the mesh has no tangent or the mapped normal is degenerate.
fn mapped_normal(n: DVec3, tangent: DVec4, texel: [f64; 4], scale: f64) -> DVec3 {
    let t = tangent.truncate();
    let t = t - n * n.dot(t);
    if t.length_squared() <= 1e-12 {
        return n;
    }
    let t = t.normalize();
    let w = if tangent.w < 0.0 { -1.0 } else { 1.0 };
    let bt = n.cross(t) * w;
    let tn = DVec3::new(
        (texel[0] * 2.0 - 1.0) * scale,
        (texel[1] * 2.0 - 1.0) * scale,
        texel[2] * 2.0 - 1.0,
    );
    let mapped = t * tn.x + bt * tn.y + n * tn.z;
    if mapped.length_squared() > 1e-12 {
        mapped.normalize()
    } else {
        n
    }
}

/// The ray's parameter where it meets `t`'s plane, and the barycentrics there
/// (outside the triangle where one is negative); `None` if parallel.
fn plane_hit(t: &Triangle, o: DVec3, d: DVec3) -> Option<(f64, DVec3)> {
    let (e1, e2) = (t.p[1] - t.p[0], t.p[2] - t.p[0]);
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-14 {
        return None;
    }
    let s = o - t.p[0];
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let v = d.dot(q) / det;
    let dist = e2.dot(q) / det;
    Some((dist, DVec3::new(1.0 - u - v, u, v)))
}

/// The 4×4 ordered-dither threshold of pixel (x, y) that
/// [`crate::scene::AlphaMode::Blend`] compares the alpha with: (B + 0.5)/16 for the
/// Bayer matrix B.
pub fn dither_threshold(x: u32, y: u32) -> f64 {
    const BAYER: [u32; 16] = [0, 8, 2, 10, 12, 4, 14, 6, 3, 11, 1, 9, 15, 7, 13, 5];
    (BAYER[((y & 3) * 4 + (x & 3)) as usize] as f64 + 0.5) / 16.0
}
