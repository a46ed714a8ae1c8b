//! Back-face culling of closed meshes changes no pixel of the G-buffer: the default
//! scene, and a sphere the near plane cuts open or the camera is inside, render the
//! same G-buffer as copies whose spheres are made open (one far-away triangle
//! added), which are always drawn two-sided.

use crate::common;

use common::*;
use glam::Vec3;
use lightsum::scene::{Camera, Mesh, Vertex};
use lightsum::{GBuffer, RenderSettings, Scene};

/// `scene` with every closed mesh opened by one extra triangle far below the scene,
/// outside every view used here.
fn opened(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    for mesh in &mut s.meshes {
        if mesh.is_closed_outward() {
            let base = mesh.vertices.len() as u32;
            for p in [
                Vec3::new(0.0, -1e3, 0.0),
                Vec3::new(1.0, -1e3, 0.0),
                Vec3::new(0.0, -1e3, 1.0),
            ] {
                mesh.vertices.push(Vertex::new(p, Vec3::Y));
            }
            mesh.indices.extend([base, base + 1, base + 2]);
            assert!(!mesh.is_closed_outward());
        }
    }
    s
}

fn gbuffer(scene: &Scene, w: u32, h: u32) -> GBuffer {
    let settings = RenderSettings {
        read_gbuffer: true,
        ..RenderSettings::new(w, h)
    };
    with_renderer(|r| r.render(scene, &settings).expect("render"))
        .gbuffer
        .expect("G-buffer read back")
}

/// Both G-buffers hold the same surfaces bit for bit; returns the covered pixels.
fn assert_same_surfaces(culled: &GBuffer, two_sided: &GBuffer, what: &str) -> usize {
    let mut covered = 0;
    for i in 0..culled.material.len() {
        let same = culled.position[i] == two_sided.position[i]
            && culled.normal[i] == two_sided.normal[i]
            && culled.material[i] == two_sided.material[i];
        assert!(
            same,
            "{what}: pixel {i} differs: {:?} {:?} {} vs {:?} {:?} {}",
            culled.position[i],
            culled.normal[i],
            culled.material[i],
            two_sided.position[i],
            two_sided.normal[i],
            two_sided.material[i]
        );
        covered += usize::from(culled.position[i][3] == 1.0);
    }
    covered
}

#[test]
fn culling_the_default_scenes_back_faces_changes_no_pixel() {
    let scene = Scene::default_scene();
    assert!(
        scene.meshes.iter().any(Mesh::is_closed_outward),
        "the default scene's spheres are closed: the test would compare two-sided twice"
    );
    let (w, h) = (192, 108);
    let culled = gbuffer(&scene, w, h);
    let two_sided = gbuffer(&opened(&scene), w, h);
    let covered = assert_same_surfaces(&culled, &two_sided, "default scene");
    assert!(
        covered > (w * h) as usize / 2,
        "only {covered} pixels covered"
    );
}

#[test]
fn a_sphere_cut_open_by_the_near_plane_or_around_the_camera_shows_its_inside() {
    let mut scene = Scene::single_sphere();
    scene.background = Vec3::new(0.1, 0.2, 0.3);
    let (w, h) = (64, 48);
    // The near plane (0.05 from the eye) cuts the unit sphere's cap off, then the eye
    // is inside the sphere: in both, back faces (the inside) fill the middle of the
    // image, and culling them would leave holes.
    for (what, eye) in [
        ("cut open", Vec3::new(0.0, 0.0, 1.03)),
        ("inside", Vec3::new(0.2, 0.1, 0.3)),
    ] {
        scene.camera = Camera::look_at(eye, Vec3::ZERO);
        let culled = gbuffer(&scene, w, h);
        let two_sided = gbuffer(&opened(&scene), w, h);
        assert_same_surfaces(&culled, &two_sided, what);
        let centre = (h / 2 * w + w / 2) as usize;
        assert_eq!(
            culled.position[centre][3], 1.0,
            "{what}: the centre shows the sphere"
        );
        let n = Vec3::from_slice(&culled.normal[centre][..3]);
        let p = Vec3::from_slice(&culled.position[centre][..3]);
        assert!(
            n.dot(p) < 0.0,
            "{what}: the centre shows the inside (normal {n} at {p})"
        );
    }
}
