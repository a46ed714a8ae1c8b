//! A perspective camera.

use glam::{Mat4, Vec3};

/// A pinhole camera looking from `position` at `target`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position.
    pub position: Vec3,
    /// Point looked at.
    pub target: Vec3,
    /// Up direction (not parallel to the view direction).
    pub up: Vec3,
    /// Vertical field of view in degrees, in (0, 180).
    pub fov_y_degrees: f32,
    /// Near plane distance (> 0).
    pub near: f32,
    /// Far plane distance (> near).
    pub far: f32,
    /// `Some(h)`: an orthographic camera whose view volume is 2h high (and 2h·aspect
    /// wide); `fov_y_degrees` is then unused and the viewer direction is the same at
    /// every pixel.
    pub orthographic: Option<f32>,
}

impl Camera {
    /// A camera at `position` looking at `target`, y up, 45° field of view.
    pub fn look_at(position: Vec3, target: Vec3) -> Self {
        Self {
            position,
            target,
            up: Vec3::Y,
            fov_y_degrees: 45.0,
            near: 0.05,
            far: 200.0,
            orthographic: None,
        }
    }

    /// World → Vulkan clip space: right-handed view, depth in [0, 1], and y flipped
    /// so that image row 0 is the top of the picture.
    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        let view = Mat4::look_at_rh(self.position, self.target, self.up);
        let mut proj = match self.orthographic {
            Some(h) => Mat4::orthographic_rh(-h * aspect, h * aspect, -h, h, self.near, self.far),
            None => {
                Mat4::perspective_rh(self.fov_y_degrees.to_radians(), aspect, self.near, self.far)
            }
        };
        proj.y_axis.y = -proj.y_axis.y;
        proj * view
    }
}
