//! Lights: point, directional and spot, with the seed's attenuation forms.

use glam::Vec3;

/// Distance attenuation att(r).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Attenuation {
    /// att = 1.
    None,
    /// att = 1 / max(r, r_min)², r_min > 0.
    InverseSquare {
        /// Distance below which the light stops getting brighter.
        r_min: f32,
    },
    /// KHR_lights_punctual's recommended falloff:
    /// att = clamp(1 − (r/range)⁴, 0, 1) / max(r, r_min)², reaching 0 at `range`.
    Windowed {
        /// Distance below which the light stops getting brighter (> 0).
        r_min: f32,
        /// Distance at which the light has faded out (> 0).
        range: f32,
    },
    /// att = 1 / (a1 + a2·r + a3·r²), with a1, a2, a3 ≥ 0 and a1 > 0.
    Polynomial {
        /// Constant term.
        a1: f32,
        /// Linear term.
        a2: f32,
        /// Quadratic term.
        a3: f32,
    },
}

/// Where a light is and how it radiates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightKind {
    /// Radiates evenly from a position.
    Point {
        /// World-space position.
        position: Vec3,
    },
    /// A point at infinity; never attenuated.
    Directional {
        /// The direction the light travels (towards the scene); need not be unit.
        direction: Vec3,
    },
    /// A cone from a position: spot = cos^k θ for θ ≤ θ_L, else 0.
    Spot {
        /// World-space position.
        position: Vec3,
        /// Axis of the cone (where it points); need not be unit.
        direction: Vec3,
        /// θ_L in degrees, in (0, 90].
        cutoff_degrees: f32,
        /// k ≥ 0.
        exponent: f32,
    },
    /// The spot of glTF's KHR_lights_punctual: full intensity inside the inner cone,
    /// zero outside the outer one, and between them spot = t² with
    /// t = clamp((cos θ − cos θ_outer) / (cos θ_inner − cos θ_outer), 0, 1) (the
    /// denominator kept ≥ 0.001, as the extension's reference code does).
    SpotSmooth {
        /// World-space position.
        position: Vec3,
        /// Axis of the cone; need not be unit.
        direction: Vec3,
        /// Inner cone angle in degrees, in [0, outer).
        inner_degrees: f32,
        /// Outer cone angle in degrees, in (inner, 90].
        outer_degrees: f32,
    },
}

/// A light of RGB intensity I (≥ 0 per channel).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    /// Kind and placement.
    pub kind: LightKind,
    /// I_j, linear RGB.
    pub intensity: Vec3,
    /// att_j(d_j); ignored by directional lights.
    pub attenuation: Attenuation,
}

impl Light {
    /// Whether the light is attenuated but never falls to zero: 1/max(r, r_min)² and
    /// 1/(a1 + a2·r + a3·r²) (not windowed, not unattenuated, not directional). Beyond
    /// any culling range such a light still adds to every pixel: the far field's.
    pub fn reaches_everywhere(&self) -> bool {
        !matches!(self.kind, LightKind::Directional { .. })
            && matches!(
                self.attenuation,
                Attenuation::InverseSquare { .. } | Attenuation::Polynomial { .. }
            )
    }

    /// The distance beyond which this light's incident radiance I·spot·att is below
    /// `epsilon` in every channel (spot ≤ 1), so culling may drop it there; infinite
    /// for directional lights and for attenuation that never falls below ε.
    ///
    /// ```
    /// use lightsum::glam::Vec3;
    /// use lightsum::scene::{Attenuation, Light};
    /// let bulb = Light::point(Vec3::ZERO, Vec3::splat(4.0), Attenuation::InverseSquare { r_min: 0.1 });
    /// // 4 / d² falls to ε = 0.01 at d = 20.
    /// assert!((bulb.cull_range(0.01) - 20.0).abs() < 1e-3);
    /// // A windowed light never reaches past its range.
    /// let lamp = Light::point(Vec3::ZERO, Vec3::splat(4.0), Attenuation::Windowed { r_min: 0.1, range: 5.0 });
    /// assert!((lamp.cull_range(0.01) - 5.0).abs() < 1e-3);
    /// let sun = Light::directional(-Vec3::Y, Vec3::ONE);
    /// assert_eq!(sun.cull_range(0.01), f32::INFINITY);
    /// ```
    pub fn cull_range(&self, epsilon: f32) -> f32 {
        if matches!(self.kind, LightKind::Directional { .. }) {
            return f32::INFINITY;
        }
        let i = self.intensity.max_element() as f64;
        let e = epsilon as f64;
        if i <= 0.0 {
            return 0.0;
        }
        // Smallest d with att(d) ≤ ε / I, i.e. the attenuation's denominator ≥ I / ε.
        let need = i / e;
        let range = match self.attenuation {
            Attenuation::None => f64::INFINITY,
            Attenuation::InverseSquare { r_min } => need.sqrt().max(r_min as f64),
            Attenuation::Windowed { r_min, range } => {
                need.sqrt().max(r_min as f64).min(range as f64)
            }
            Attenuation::Polynomial { a1, a2, a3 } => {
                let (a1, a2, a3) = (a1 as f64, a2 as f64, a3 as f64);
                if a1 >= need {
                    0.0
                } else if a3 > 0.0 {
                    (-a2 + (a2 * a2 + 4.0 * a3 * (need - a1)).sqrt()) / (2.0 * a3)
                } else if a2 > 0.0 {
                    (need - a1) / a2
                } else {
                    f64::INFINITY
                }
            }
        };
        // Round up: the bound must never be short of the true distance.
        (range * (1.0 + 1e-6)) as f32
    }

    /// A spot light with the smooth cone of KHR_lights_punctual.
    pub fn spot_smooth(
        position: Vec3,
        direction: Vec3,
        inner_degrees: f32,
        outer_degrees: f32,
        intensity: Vec3,
        attenuation: Attenuation,
    ) -> Self {
        Self {
            kind: LightKind::SpotSmooth {
                position,
                direction,
                inner_degrees,
                outer_degrees,
            },
            intensity,
            attenuation,
        }
    }

    /// A point light.
    pub fn point(position: Vec3, intensity: Vec3, attenuation: Attenuation) -> Self {
        Self {
            kind: LightKind::Point { position },
            intensity,
            attenuation,
        }
    }

    /// A directional light travelling along `direction`.
    pub fn directional(direction: Vec3, intensity: Vec3) -> Self {
        Self {
            kind: LightKind::Directional { direction },
            intensity,
            attenuation: Attenuation::None,
        }
    }

    /// A spot light.
    pub fn spot(
        position: Vec3,
        direction: Vec3,
        cutoff_degrees: f32,
        exponent: f32,
        intensity: Vec3,
        attenuation: Attenuation,
    ) -> Self {
        Self {
            kind: LightKind::Spot {
                position,
                direction,
                cutoff_degrees,
                exponent,
            },
            intensity,
            attenuation,
        }
    }
}
