//! The built-in scenes.

use super::*;

/// Names and one-line descriptions of the scenes built into lightsum.
pub const BUILTIN_SCENES: &[(&str, &str)] = &[
    (
        "default",
        "15 spheres (plastics, metals, a shininess sweep) on a ground plane, \
         128 coloured point lights, a spot and a directional light",
    ),
    ("sphere", "one white plastic sphere lit by one point light"),
];

impl Scene {
    /// A `size`-wide ground plane at y = 0 (material 0) and a UV sphere of `segments`
    /// segments (and half as many rings) placed by `sphere` (material 1, unit radius
    /// at the origin before it), without lights; the camera looks at the sphere from
    /// the front and above, the ambient is dim and the background black. Callers set
    /// what their stage needs differently.
    pub fn sphere_on_plane(
        ground: Material,
        sphere_material: Material,
        size: f32,
        segments: u32,
        sphere: Mat4,
    ) -> Scene {
        Scene {
            meshes: vec![Mesh::plane(size), Mesh::uv_sphere(segments, segments / 2)],
            objects: vec![
                Object {
                    mesh: 0,
                    transform: Mat4::IDENTITY,
                    material: 0,
                },
                Object {
                    mesh: 1,
                    transform: sphere,
                    material: 1,
                },
            ],
            materials: vec![ground, sphere_material],
            lights: Vec::new(),
            camera: Camera::look_at(Vec3::new(0.0, 3.0, 5.0), Vec3::new(0.0, 0.6, 0.0)),
            ambient: Vec3::splat(0.03),
            background: Vec3::ZERO,
            textures: Vec::new(),
        }
    }

    /// A built-in scene by name (see [`BUILTIN_SCENES`]).
    pub fn builtin(name: &str) -> Option<Scene> {
        match name {
            "default" => Some(Scene::default_scene()),
            "sphere" => Some(Scene::single_sphere()),
            _ => None,
        }
    }

    /// The showcase: a grid of spheres in the seed's materials on a ground plane.
    ///
    /// Front row: plastics (coloured diffuse, white highlight). Middle row: metals
    /// (highlight in the metal's colour). Back row: one plastic with k = 2 … 512, the
    /// highlight shrinking as k grows. Lit by 128 coloured point lights (half with
    /// 1/max(r, r_min)², half with 1/(a1 + a2 r + a3 r²)), a spot light whose cone
    /// falls on the ground at the front left, and a dim directional light.
    pub fn default_scene() -> Scene {
        Scene {
            meshes: vec![Mesh::plane(16.0), Mesh::uv_sphere(64, 32)],
            objects: showcase_objects(),
            materials: showcase_materials(),
            lights: showcase_lights(),
            camera: Camera::look_at(Vec3::new(0.0, 4.6, 7.0), Vec3::new(0.0, 0.2, 0.1)),
            ambient: Vec3::splat(0.04),
            background: Vec3::new(0.015, 0.02, 0.03),
            textures: Vec::new(),
        }
    }

    /// One unit sphere at the origin, one white point light at the upper right front.
    pub fn single_sphere() -> Scene {
        Scene {
            meshes: vec![Mesh::uv_sphere(48, 24)],
            objects: vec![Object {
                mesh: 0,
                transform: Mat4::IDENTITY,
                material: 0,
            }],
            materials: vec![Material::plastic(
                "white plastic",
                Vec3::splat(0.8),
                0.5,
                32.0,
            )],
            lights: vec![Light::point(
                Vec3::new(2.0, 2.0, 3.0),
                Vec3::splat(12.0),
                Attenuation::InverseSquare { r_min: 0.1 },
            )],
            camera: Camera::look_at(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO),
            ambient: Vec3::splat(0.05),
            background: Vec3::ZERO,
            textures: Vec::new(),
        }
    }
}

/// The showcase's ground, then its spheres' materials row by row: plastics, metals,
/// the shininess sweep.
fn showcase_materials() -> Vec<Material> {
    let mut materials = vec![Material::plastic("ground", Vec3::splat(0.32), 0.2, 16.0)];
    let plastics = [
        ("red plastic", Vec3::new(0.80, 0.08, 0.06)),
        ("green plastic", Vec3::new(0.10, 0.60, 0.12)),
        ("blue plastic", Vec3::new(0.08, 0.18, 0.80)),
        ("yellow plastic", Vec3::new(0.85, 0.65, 0.05)),
        ("white plastic", Vec3::splat(0.85)),
    ];
    for (name, color) in plastics {
        materials.push(Material::plastic(name, color, 0.6, 48.0));
    }
    materials.extend([
        Material::copper(),
        Material::gold(),
        Material::silver(),
        Material::aluminium(),
        Material::brass(),
    ]);
    for k in [2.0, 8.0, 32.0, 128.0, 512.0] {
        materials.push(Material::plastic(
            &format!("k={k}"),
            Vec3::new(0.35, 0.38, 0.45),
            0.8,
            k,
        ));
    }
    materials
}

/// The ground plane (mesh 0) and a 5 × 3 grid of spheres (mesh 1) standing on it,
/// each in its own material.
fn showcase_objects() -> Vec<Object> {
    let mut objects = vec![Object {
        mesh: 0,
        transform: Mat4::IDENTITY,
        material: 0,
    }];
    let radius = 0.5;
    for row in 0..3 {
        for col in 0..5 {
            let center = Vec3::new((col as f32 - 2.0) * 1.25, radius, (1.0 - row as f32) * 1.45);
            objects.push(Object {
                mesh: 1,
                transform: Mat4::from_translation(center) * Mat4::from_scale(Vec3::splat(radius)),
                material: 1 + row * 5 + col,
            });
        }
    }
    objects
}

/// 128 coloured point lights in a ring around the spheres, a spot light and a dim
/// directional light.
fn showcase_lights() -> Vec<Light> {
    let mut rng = SplitMix64::new(0x1164_756d);
    let mut lights = Vec::new();
    for i in 0..128 {
        let angle = std::f32::consts::TAU * (i as f32 + rng.next_f32()) / 128.0;
        let radius = rng.range(2.0, 6.0);
        let position = Vec3::new(
            angle.cos() * radius,
            rng.range(0.4, 2.6),
            angle.sin() * radius * 0.8,
        );
        let color = hue(rng.next_f32()).lerp(Vec3::ONE, 0.1);
        let attenuation = if i % 2 == 0 {
            Attenuation::InverseSquare { r_min: 0.25 }
        } else {
            Attenuation::Polynomial {
                a1: 1.0,
                a2: 0.0,
                a3: 1.5,
            }
        };
        lights.push(Light::point(position, color * 0.2, attenuation));
    }
    let spot_target = Vec3::new(-2.6, 0.0, 2.7);
    let spot_position = Vec3::new(-1.2, 5.0, 4.2);
    lights.push(Light::spot(
        spot_position,
        spot_target - spot_position,
        16.0,
        6.0,
        Vec3::new(1.0, 0.95, 0.85) * 14.0,
        Attenuation::InverseSquare { r_min: 0.5 },
    ));
    lights.push(Light::directional(
        Vec3::new(-0.4, -1.0, -0.5),
        Vec3::new(0.16, 0.15, 0.13),
    ));
    lights
}
