//! Materials of the seed's model: emission, ambient, diffuse and specular reflection
//! constants and a shininess exponent, evaluated with Phong or Blinn-Phong.

use glam::Vec3;

/// Which specular term a material uses (both in the seed's convention, no 1/π).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ShadingModel {
    /// spec = max(0, ⟨r, v⟩)^k with r = 2n⟨n,l⟩ − l.
    #[default]
    Phong,
    /// spec = max(0, ⟨n, h⟩)^(4k) with h = normalize(l + v).
    BlinnPhong,
}

/// A material. Reflection constants are linear RGB in [0, 1].
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// For messages.
    pub name: String,
    /// Specular model.
    pub model: ShadingModel,
    /// I_e, self-emitted intensity (≥ 0, may exceed 1).
    pub emission: Vec3,
    /// ρ_a.
    pub ambient: Vec3,
    /// ρ_d.
    pub diffuse: Vec3,
    /// ρ_s: white for plastics (dielectrics), coloured for metals (conductors).
    pub specular: Vec3,
    /// k ≥ 1.
    pub shininess: f32,
}

/// Linear-RGB reflectance at normal incidence (F0) of metals, from Real-Time
/// Rendering, 4th ed. (Akenine-Möller et al., 2018), Table 9.2, which derives them
/// from measured spectral indices of refraction. Used as ρ_s of the metal presets.
pub mod metal_f0 {
    use glam::Vec3;
    /// Copper.
    pub const COPPER: Vec3 = Vec3::new(0.955, 0.638, 0.538);
    /// Gold.
    pub const GOLD: Vec3 = Vec3::new(1.000, 0.782, 0.344);
    /// Silver.
    pub const SILVER: Vec3 = Vec3::new(0.972, 0.960, 0.915);
    /// Aluminium.
    pub const ALUMINIUM: Vec3 = Vec3::new(0.913, 0.922, 0.924);
    /// Brass.
    pub const BRASS: Vec3 = Vec3::new(0.910, 0.778, 0.423);
}

impl Material {
    /// A plastic (dielectric): coloured diffuse, white specular of strength `specular`.
    pub fn plastic(name: &str, color: Vec3, specular: f32, shininess: f32) -> Self {
        Self {
            name: name.into(),
            model: ShadingModel::Phong,
            emission: Vec3::ZERO,
            ambient: color,
            diffuse: color,
            specular: Vec3::splat(specular),
            shininess,
        }
    }

    /// A metal (conductor): the specular reflection takes the metal's colour `f0`; a
    /// little diffuse of the same hue stands in for surface roughness.
    pub fn metal(name: &str, f0: Vec3, shininess: f32) -> Self {
        Self {
            name: name.into(),
            model: ShadingModel::Phong,
            emission: Vec3::ZERO,
            ambient: f0 * 0.35,
            diffuse: f0 * 0.35,
            specular: f0,
            shininess,
        }
    }

    /// Polished copper.
    pub fn copper() -> Self {
        Self::metal("copper", metal_f0::COPPER, 64.0)
    }
    /// Polished gold.
    pub fn gold() -> Self {
        Self::metal("gold", metal_f0::GOLD, 64.0)
    }
    /// Polished silver.
    pub fn silver() -> Self {
        Self::metal("silver", metal_f0::SILVER, 96.0)
    }
    /// Brushed aluminium.
    pub fn aluminium() -> Self {
        Self::metal("aluminium", metal_f0::ALUMINIUM, 24.0)
    }
    /// Brass.
    pub fn brass() -> Self {
        Self::metal("brass", metal_f0::BRASS, 48.0)
    }

    /// The same material with another specular model.
    pub fn with_model(mut self, model: ShadingModel) -> Self {
        self.model = model;
        self
    }

    /// The same material with emission `e`.
    pub fn with_emission(mut self, e: Vec3) -> Self {
        self.emission = e;
        self
    }
}
