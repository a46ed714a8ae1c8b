//! `lightsum gallery`: every figure is written, and the figures show what the
//! lecture's slides show.

use crate::common;

use common::*;
use glam::Vec3;
use lightsum::gallery::{self, Figure};
use lightsum::{Frame, RenderSettings, Renderer};

fn figure(name: &str) -> Figure {
    gallery::figures()
        .into_iter()
        .find(|f| f.file == name)
        .expect(name)
}

fn render(r: &mut Renderer, scene: &lightsum::Scene, px: u32) -> Frame {
    r.render(
        scene,
        &RenderSettings {
            read_gbuffer: true,
            ..RenderSettings::new(px, px)
        },
    )
    .unwrap()
}

fn luminance(p: &[f32; 4]) -> f32 {
    0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]
}

#[test]
fn writes_every_figure_and_a_contact_sheet() {
    with_renderer(|r| {
        let dir = output_dir("gallery");
        let paths = gallery::write_gallery(r, &dir, 40, |_| {}).unwrap();
        assert_eq!(paths.len(), gallery::figures().len() + 1);
        let mut area = 0;
        for p in &paths {
            let img = image::open(p).unwrap().to_rgb8();
            let mean: f64 = img
                .pixels()
                .map(|p| p.0.iter().map(|&c| c as f64).sum::<f64>())
                .sum::<f64>()
                / (img.width() * img.height()) as f64;
            assert!(mean > 20.0, "{} is nearly black (mean {mean})", p.display());
            if !p.ends_with("contact_sheet.png") {
                area += img.width() * img.height();
            }
        }
        let sheet = image::open(dir.join("contact_sheet.png")).unwrap();
        assert!(
            sheet.width() * sheet.height() >= area,
            "the sheet holds every figure"
        );
    });
}

/// The highlight shrinks as k grows (the parameter figure's ρs = 0.9 column).
#[test]
fn highlight_shrinks_with_k() {
    with_renderer(|r| {
        let fig = figure("05_parameters");
        let mut last = usize::MAX;
        for panel in fig.panels.iter().filter(|p| p.label.starts_with("ρs=0.9")) {
            let mut scene = panel.scene.clone();
            // Specular only, so the bright area is the highlight.
            scene.materials[0].ambient = Vec3::ZERO;
            scene.materials[0].diffuse = Vec3::ZERO;
            let frame = render(r, &scene, 96);
            let bright = frame.hdr.iter().filter(|p| luminance(p) > 0.2).count();
            assert!(
                bright > 0 && bright < last,
                "{}: {bright} highlight pixels, previous {last}",
                panel.label
            );
            last = bright;
        }
    });
}

/// Plastics reflect the light's colour (white), metals their own (copper, gold).
#[test]
fn metal_highlights_are_coloured_plastic_ones_white() {
    with_renderer(|r| {
        for panel in figure("06_plastics_metals").panels {
            let mut scene = panel.scene.clone();
            scene.materials[0].ambient = Vec3::ZERO;
            scene.materials[0].diffuse = Vec3::ZERO;
            let frame = render(r, &scene, 64);
            let peak = frame
                .hdr
                .iter()
                .max_by(|a, b| luminance(a).total_cmp(&luminance(b)))
                .unwrap();
            let chroma = (peak[0] - peak[2]) / peak[0].max(1e-6);
            match panel.label.as_str() {
                "copper" | "gold" => assert!(
                    chroma > 0.4,
                    "{}: highlight {peak:?} should be coloured",
                    panel.label
                ),
                l if l.contains("plastic") => assert!(
                    chroma.abs() < 1e-5,
                    "{l}: highlight {peak:?} should be white"
                ),
                _ => {}
            }
        }
    });
}

/// The seed's spot lights a bounded disc of the ground and nothing outside it.
#[test]
fn spot_cone_is_visible_and_hard_edged() {
    with_renderer(|r| {
        let fig = figure("08_light_types");
        let panel = fig
            .panels
            .iter()
            .find(|p| p.label.starts_with("spot cos"))
            .unwrap();
        let frame = render(r, &panel.scene, 96);
        let gb = frame.gbuffer.as_ref().unwrap();
        let ambient = panel.scene.ambient * panel.scene.materials[0].ambient;
        let ground: Vec<usize> = (0..frame.hdr.len())
            .filter(|&i| gb.material[i] == 0)
            .collect();
        let lit = ground
            .iter()
            .filter(|&&i| frame.hdr[i][0] > ambient.x + 1e-6)
            .count();
        let fraction = lit as f64 / ground.len() as f64;
        assert!(
            (0.1..0.7).contains(&fraction),
            "lit ground fraction {fraction}"
        );
        // Outside the cone exactly the ambient term remains.
        let dark = ground
            .iter()
            .filter(|&&i| (frame.hdr[i][0] - ambient.x).abs() < 1e-6)
            .count();
        assert_eq!(
            lit + dark,
            ground.len(),
            "every ground pixel is either in the cone or ambient only"
        );
    });
}

/// Attenuated lights fall off with distance on the ground; unattenuated ones do not.
#[test]
fn attenuation_falls_off_with_distance() {
    with_renderer(|r| {
        for panel in figure("09_attenuation").panels {
            let frame = render(r, &panel.scene, 96);
            let gb = frame.gbuffer.as_ref().unwrap();
            let light = match panel.scene.lights[0].kind {
                lightsum::scene::LightKind::Point { position } => position,
                _ => unreachable!(),
            };
            // Mean brightness divided by the cosine term, in rings around the light.
            let mut rings = [(0.0f64, 0usize); 3];
            for i in 0..frame.hdr.len() {
                if gb.material[i] != 0 {
                    continue;
                }
                let p = Vec3::from_slice(&gb.position[i][..3]);
                let d = p.distance(light);
                let cos = (light.y - p.y) / d;
                let ring = ((d - 1.5) / 0.75) as usize;
                if d >= 1.5 && ring < 3 {
                    rings[ring].0 += (frame.hdr[i][0] / cos) as f64;
                    rings[ring].1 += 1;
                }
            }
            let mean: Vec<f64> = rings.iter().map(|(s, n)| s / *n as f64).collect();
            if panel.label == "none" {
                assert!(
                    (mean[0] - mean[2]).abs() < 0.05 * mean[0],
                    "{}: {mean:?}",
                    panel.label
                );
            } else {
                assert!(
                    mean[0] > mean[1] && mean[1] > mean[2],
                    "{}: {mean:?}",
                    panel.label
                );
                assert!(mean[0] > 1.5 * mean[2], "{}: {mean:?}", panel.label);
            }
        }
    });
}

/// The packed G-buffer's normal is off by at most NORMAL_MAX_ERROR_DEG (the codec's
/// tests measure it); on the most sensitive sphere, the default scene's k = 512 one
/// (in the README's picture), tilting every pixel's normal that far in any of eight
/// directions moves its 8-bit value by at most one level. Writes the largest change
/// per pixel, ×64, as `gallery_normal_error/k512_change_x64.png`.
#[test]
fn normal_encoding_error_is_invisible_on_the_k512_sphere() {
    use lightsum::reference::{shade_point, tonemap, Surface};
    use lightsum::renderer::gbuffer_codec::NORMAL_MAX_ERROR_DEG;
    with_renderer(|r| {
        let scene = lightsum::Scene::default_scene();
        let k512 = scene
            .materials
            .iter()
            .position(|m| m.name == "k=512")
            .expect("the k = 512 sphere") as u32;
        let (w, h) = (480, 270);
        let settings = RenderSettings {
            read_gbuffer: true,
            ..RenderSettings::new(w, h)
        };
        let frame = r.render(&scene, &settings).unwrap();
        let gb = frame.gbuffer.as_ref().unwrap();
        let delta = NORMAL_MAX_ERROR_DEG.to_radians();
        let (mut worst, mut covered) = (0u8, 0);
        let mut img = image::RgbImage::new(w, h);
        for i in 0..gb.material.len() {
            if gb.material[i] != k512 {
                continue;
            }
            let m = &scene.materials[k512 as usize];
            covered += 1;
            let p = Vec3::from_slice(&gb.position[i][..3]).as_dvec3();
            let n = Vec3::from_slice(&gb.normal[i][..3]).as_dvec3();
            let shade = |n| {
                let s = Surface::new(p, n, gb.tangent[i], &scene.camera);
                let v = shade_point(&scene, m, &s).value.as_vec3();
                tonemap(v.to_array(), &settings.tonemap)
            };
            let base = shade(n);
            let f = Surface::new(p, n, gb.tangent[i], &scene.camera).frame;
            let mut change = 0u8;
            for k in 0..8 {
                let a = k as f64 * std::f64::consts::FRAC_PI_4;
                let axis = f.x * a.cos() + f.y * a.sin();
                let tilted = glam::DQuat::from_axis_angle(axis, delta) * n;
                let c = shade(tilted);
                for ch in 0..3 {
                    change = change.max(base[ch].abs_diff(c[ch]));
                }
            }
            worst = worst.max(change);
            let v = change.saturating_mul(64);
            img.put_pixel(i as u32 % w, i as u32 / w, image::Rgb([v, v, v]));
        }
        let dir = output_dir("gallery_normal_error");
        img.save(dir.join("k512_change_x64.png")).unwrap();
        eprintln!("k = 512 sphere: {covered} pixels, largest change {worst} of 255");
        assert!(covered > 500, "{covered} pixels cover the sphere");
        assert!(
            worst <= 1,
            "a normal {NORMAL_MAX_ERROR_DEG}° off changes a pixel by {worst}/255"
        );
    });
}
