//! `lightsum gallery`: the lecture's figures, rendered, labelled, and gathered on a
//! contact sheet.
//!
//! Each figure is a grid of panels; each panel is a small scene of its own (one
//! sphere, or a sphere on a ground plane) whose label says what differs.

use crate::error::Result;
use crate::label::{draw_text, draw_text_centered, text_width};
use crate::output::write_png;
use crate::scene::*;
use crate::{RenderSettings, Renderer};
use glam::{Mat4, Vec3};
use image::{Rgb, RgbImage};
use std::path::{Path, PathBuf};

/// One panel: a scene and what its label says.
pub struct Panel {
    /// Shown under the panel.
    pub label: String,
    /// What is rendered.
    pub scene: Scene,
}

/// One figure of the gallery.
pub struct Figure {
    /// File name (without extension) in the output folder.
    pub file: &'static str,
    /// Shown above the figure.
    pub title: &'static str,
    /// Panels per row.
    pub columns: usize,
    /// The panels, row by row.
    pub panels: Vec<Panel>,
}

const LABEL_SCALE: u32 = 1;
const TITLE_SCALE: u32 = 2;
const LABEL_H: u32 = 8 * LABEL_SCALE + 8;
const TITLE_H: u32 = 8 * TITLE_SCALE + 12;
const TEXT: [u8; 3] = [235, 235, 235];
const BAR: [u8; 3] = [24, 24, 28];

/// A sphere of radius 1 at the origin on black, seen from the front.
fn sphere(m: Material, lights: Vec<Light>, ambient: f32) -> Scene {
    Scene {
        meshes: vec![Mesh::uv_sphere(64, 32)],
        objects: vec![Object {
            mesh: 0,
            transform: Mat4::IDENTITY,
            material: 0,
        }],
        materials: vec![m],
        lights,
        camera: Camera {
            fov_y_degrees: 40.0,
            ..Camera::look_at(Vec3::new(0.0, 0.0, 3.4), Vec3::ZERO)
        },
        ambient: Vec3::splat(ambient),
        background: Vec3::ZERO,
        textures: Vec::new(),
    }
}

/// A sphere standing on a ground plane, seen from the front and above.
fn stage(sphere: Material, lights: Vec<Light>) -> Scene {
    Scene {
        lights,
        camera: Camera::look_at(Vec3::new(0.0, 3.2, 4.6), Vec3::new(0.0, 0.3, 0.0)),
        ..Scene::sphere_on_plane(
            Material::plastic("ground", Vec3::splat(0.6), 0.1, 8.0),
            sphere,
            12.0,
            64,
            Mat4::from_translation(Vec3::new(0.0, 0.7, 0.0)) * Mat4::from_scale(Vec3::splat(0.7)),
        )
    }
}

/// The lecture's key light: a white, unattenuated point light at the upper left.
fn key(intensity: f32) -> Light {
    Light::point(
        Vec3::new(-2.5, 2.5, 3.5),
        Vec3::splat(intensity),
        Attenuation::None,
    )
}

fn fill(intensity: f32) -> Light {
    Light::point(
        Vec3::new(3.0, -0.5, 2.5),
        Vec3::splat(intensity),
        Attenuation::None,
    )
}

fn red_plastic() -> Material {
    Material::plastic("red plastic", Vec3::new(0.75, 0.08, 0.06), 0.8, 32.0)
}

/// The stage's sphere in the light and attenuation figures.
fn white() -> Material {
    Material::plastic("white", Vec3::splat(0.8), 0.5, 32.0)
}

/// The figures, in the lecture's order.
pub fn figures() -> Vec<Figure> {
    let mut figs = term_figures();
    figs.extend([
        parameters(),
        plastics_metals(),
        phong_blinn(),
        light_types(),
        attenuations(),
        cook_torrance(),
        ward(),
    ]);
    figs
}

/// One sphere of red plastic with only the chosen terms of the Phong sum.
fn terms(
    file: &'static str,
    title: &'static str,
    label: &str,
    ambient: bool,
    diffuse: bool,
    specular: bool,
) -> Figure {
    let mut m = red_plastic();
    if !ambient {
        m.ambient = Vec3::ZERO;
    }
    if !diffuse {
        m.diffuse = Vec3::ZERO;
    }
    if !specular {
        m.specular = Vec3::ZERO;
    }
    Figure {
        file,
        title,
        columns: 1,
        panels: vec![Panel {
            label: label.into(),
            scene: sphere(m, vec![key(1.0)], 0.25),
        }],
    }
}

/// Figures 1–4: the terms of the Phong sum, then the sum.
fn term_figures() -> Vec<Figure> {
    vec![
        terms("01_ambient", "Ambient only", "ρa·Ia", true, false, false),
        terms(
            "02_diffuse_ambient",
            "Diffuse + ambient",
            "ρa·Ia + ρd<n,l>I",
            true,
            true,
            false,
        ),
        terms(
            "03_specular",
            "Specular only",
            "ρs<r,v>^k I",
            false,
            false,
            true,
        ),
        terms(
            "04_phong",
            "The full Phong sum",
            "ambient+diffuse+specular",
            true,
            true,
            true,
        ),
    ]
}

/// Figure 5: ρs across, k down.
fn parameters() -> Figure {
    let mut params = Vec::new();
    for k in [2.0, 8.0, 32.0, 128.0] {
        for rho_s in [0.1, 0.3, 0.5, 0.7, 0.9] {
            let m = Material::plastic("blue", Vec3::new(0.08, 0.18, 0.6), rho_s, k);
            params.push(Panel {
                label: format!("ρs={rho_s} k={k}"),
                scene: sphere(m, vec![key(1.0)], 0.1),
            });
        }
    }
    Figure {
        file: "05_parameters",
        title: "Effect of parameters: ρs across, k down",
        columns: 5,
        panels: params,
    }
}

/// Figure 6: plastics against metals.
fn plastics_metals() -> Figure {
    let materials = [
        Material::plastic("red plastic", Vec3::new(0.75, 0.08, 0.06), 0.6, 48.0),
        Material::plastic("green plastic", Vec3::new(0.1, 0.55, 0.12), 0.6, 48.0),
        Material::plastic("blue plastic", Vec3::new(0.08, 0.18, 0.7), 0.6, 48.0),
        Material::plastic("white plastic", Vec3::splat(0.8), 0.6, 48.0),
        Material::copper(),
        Material::gold(),
        Material::silver(),
        Material::aluminium(),
    ];
    Figure {
        file: "06_plastics_metals",
        title: "Plastics (white highlight) vs metals (coloured highlight)",
        columns: 4,
        panels: materials
            .into_iter()
            .map(|m| Panel {
                label: m.name.clone(),
                scene: sphere(m, vec![key(1.0), fill(0.5)], 0.1),
            })
            .collect(),
    }
}

/// Figure 7: Phong against Blinn-Phong at matching exponents.
fn phong_blinn() -> Figure {
    let mut blinn = Vec::new();
    for model in [ShadingModel::Phong, ShadingModel::BlinnPhong] {
        for k in [4.0, 16.0, 64.0, 256.0] {
            let m = Material::plastic("p", Vec3::new(0.1, 0.35, 0.15), 0.9, k).with_model(model);
            let label = match model {
                ShadingModel::Phong => format!("Phong k={k}"),
                _ => format!("Blinn 4k={}", 4.0 * k),
            };
            let light = Light::point(Vec3::new(-3.5, 1.2, 1.2), Vec3::ONE, Attenuation::None);
            blinn.push(Panel {
                label,
                scene: sphere(m, vec![light], 0.1),
            });
        }
    }
    Figure {
        file: "07_phong_blinn",
        title: "Phong (top) vs Blinn-Phong (bottom)",
        columns: 4,
        panels: blinn,
    }
}

/// Figure 8: the four kinds of light on the stage.
fn light_types() -> Figure {
    let light_types = vec![
        (
            "point",
            Light::point(
                Vec3::new(1.2, 2.2, 1.2),
                Vec3::splat(4.0),
                Attenuation::InverseSquare { r_min: 0.1 },
            ),
        ),
        (
            "directional",
            Light::directional(Vec3::new(-1.0, -1.2, -0.6), Vec3::splat(0.9)),
        ),
        (
            "spot cos^k, θL=22°",
            Light::spot(
                Vec3::new(-0.8, 4.0, 1.5),
                Vec3::new(0.8, -4.0, -1.5),
                22.0,
                8.0,
                Vec3::splat(14.0),
                Attenuation::InverseSquare { r_min: 0.1 },
            ),
        ),
        (
            "spot smooth 12°-26°",
            Light::spot_smooth(
                Vec3::new(-0.8, 4.0, 1.5),
                Vec3::new(0.8, -4.0, -1.5),
                12.0,
                26.0,
                Vec3::splat(14.0),
                Attenuation::InverseSquare { r_min: 0.1 },
            ),
        ),
    ];
    Figure {
        file: "08_light_types",
        title: "Point vs directional vs spot lights",
        columns: 4,
        panels: light_types
            .into_iter()
            .map(|(l, light)| Panel {
                label: l.into(),
                scene: stage(white(), vec![light]),
            })
            .collect(),
    }
}

/// Figure 9: two forms of distance attenuation and none.
fn attenuations() -> Figure {
    let p = Vec3::new(1.5, 1.3, 1.0);
    let attenuations = vec![
        (
            "1/max(r,rmin)^2",
            Attenuation::InverseSquare { r_min: 0.1 },
            1.4,
        ),
        (
            "1/(1+0.5r+0.5r^2)",
            Attenuation::Polynomial {
                a1: 1.0,
                a2: 0.5,
                a3: 0.5,
            },
            2.2,
        ),
        ("none", Attenuation::None, 0.6),
    ];
    Figure {
        file: "09_attenuation",
        title: "Distance attenuation: two forms and none",
        columns: 3,
        panels: attenuations
            .into_iter()
            .map(|(l, a, i)| Panel {
                label: l.into(),
                scene: stage(white(), vec![Light::point(p, Vec3::splat(i), a)]),
            })
            .collect(),
    }
}

/// Figure 10: Cook-Torrance gold across roughness, GGX and Beckmann.
fn cook_torrance() -> Figure {
    let mut ct = Vec::new();
    for ggx in [true, false] {
        for alpha in [0.05, 0.1, 0.2, 0.4, 0.7] {
            let mut m = Material::cook_torrance("gold", Vec3::ZERO, metal_f0::GOLD, alpha, ggx);
            m.ambient = metal_f0::GOLD * 0.3;
            let name = if ggx { "GGX" } else { "Beckmann" };
            ct.push(Panel {
                label: format!("{name} α={alpha}"),
                scene: sphere(m, vec![key(3.0), fill(1.0)], 0.1),
            });
        }
    }
    Figure {
        file: "10_cook_torrance",
        title: "Cook-Torrance gold across roughness: GGX (top), Beckmann (bottom)",
        columns: 5,
        panels: ct,
    }
}

/// Figure 11: Ward across anisotropy.
fn ward() -> Figure {
    let ward = [
        (0.15, 0.15),
        (0.08, 0.3),
        (0.04, 0.5),
        (0.3, 0.08),
        (0.5, 0.04),
    ]
    .into_iter()
    .map(|(ax, ay)| {
        let m = Material {
            ambient: Vec3::splat(0.05),
            ..Material::ward("brushed", Vec3::splat(0.05), Vec3::splat(0.8), ax, ay)
        };
        Panel {
            label: format!("αx={ax} αy={ay}"),
            scene: sphere(m, vec![key(3.0), fill(1.0)], 0.1),
        }
    })
    .collect();
    Figure {
        file: "11_ward",
        title: "Ward across anisotropy (x along the parallels)",
        columns: 5,
        panels: ward,
    }
}

/// Panel sizes the gallery accepts, in pixels.
pub const PANEL_SIZES: std::ops::RangeInclusive<u32> = 16..=2048;

/// Renders the figure's panels, `panel` pixels square each (in [`PANEL_SIZES`]), into
/// one labelled image.
pub fn render_figure(renderer: &mut Renderer, figure: &Figure, panel: u32) -> Result<RgbImage> {
    if !PANEL_SIZES.contains(&panel) {
        return Err(crate::Error::invalid(
            "panel",
            format!(
                "{panel} is not in {}..={}",
                PANEL_SIZES.start(),
                PANEL_SIZES.end()
            ),
        ));
    }
    let columns = figure.columns.max(1) as u32;
    let rows = (figure.panels.len() as u32).div_ceil(columns);
    let width = (columns * panel).max(text_width(figure.title, TITLE_SCALE) + 16);
    let height = TITLE_H + rows * (panel + LABEL_H);
    let mut img = RgbImage::from_pixel(width, height, Rgb(BAR));
    draw_text(&mut img, 8, 6, figure.title, TITLE_SCALE, TEXT);
    for (i, p) in figure.panels.iter().enumerate() {
        let frame = renderer.render(&p.scene, &RenderSettings::new(panel, panel))?;
        let (col, row) = (i as u32 % columns, i as u32 / columns);
        let (x0, y0) = (col * panel, TITLE_H + row * (panel + LABEL_H));
        for (j, px) in frame.ldr.iter().enumerate() {
            let (x, y) = (j as u32 % panel, j as u32 / panel);
            img.put_pixel(x0 + x, y0 + y, Rgb([px[0], px[1], px[2]]));
        }
        draw_text_centered(
            &mut img,
            x0 as i64,
            panel,
            (y0 + panel + 4) as i64,
            &p.label,
            LABEL_SCALE,
            TEXT,
        );
    }
    Ok(img)
}

/// Lays figures out left to right, wrapping rows at `max_width` pixels.
pub fn contact_sheet(figures: &[RgbImage], max_width: u32) -> RgbImage {
    const GAP: u32 = 8;
    let mut placed = Vec::new();
    let (mut x, mut y, mut row_h, mut width) = (GAP, GAP, 0, 0);
    for img in figures {
        if x > GAP && x + img.width() + GAP > max_width {
            x = GAP;
            y += row_h + GAP;
            row_h = 0;
        }
        placed.push((x, y));
        x += img.width() + GAP;
        row_h = row_h.max(img.height());
        width = width.max(x);
    }
    let mut sheet = RgbImage::from_pixel(width.max(1), y + row_h + GAP, Rgb([8, 8, 10]));
    for (img, (x, y)) in figures.iter().zip(placed) {
        image::imageops::replace(&mut sheet, img, x as i64, y as i64);
    }
    sheet
}

/// Renders every figure into `dir` (created if needed) as `NAME.png`, plus
/// `contact_sheet.png`; `progress` hears of each file written. Returns the paths.
pub fn write_gallery(
    renderer: &mut Renderer,
    dir: &Path,
    panel: u32,
    mut progress: impl FnMut(&Path),
) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| crate::Error::Output {
        path: dir.display().to_string(),
        reason: e.to_string(),
    })?;
    let mut images = Vec::new();
    let mut paths = Vec::new();
    for figure in figures() {
        let img = render_figure(renderer, &figure, panel)?;
        let path = dir.join(format!("{}.png", figure.file));
        write_png(&img, &path)?;
        progress(&path);
        paths.push(path);
        images.push(img);
    }
    let sheet = contact_sheet(&images, 1800);
    let path = dir.join("contact_sheet.png");
    write_png(&sheet, &path)?;
    progress(&path);
    paths.push(path);
    Ok(paths)
}
