//! Camera rays: a pinhole perspective projection, and a camera that frames a scene without one.

use crate::geometry::Ray;
use crate::scene::{Camera, Scene};
use glam::{Vec2, Vec3};

/// A pinhole camera set up for one image: world-space rays through film positions.
#[derive(Clone, Copy, Debug)]
pub struct PinholeCamera {
    position: Vec3,
    forward: Vec3,
    /// Camera right, scaled to half the film width at unit distance.
    right: Vec3,
    /// Camera up, scaled to half the film height at unit distance.
    up: Vec3,
    /// Film size in pixels.
    size: Vec2,
}

impl PinholeCamera {
    /// `camera` with its vertical field of view over an image of `width × height` pixels; the
    /// horizontal field follows from the image's aspect (the glTF aspect is not used, so the
    /// picture is never stretched).
    ///
    /// # Panics
    /// In debug builds, when `camera.forward` and `camera.up` are parallel.
    pub fn new(camera: &Camera, width: u32, height: u32) -> PinholeCamera {
        let forward = camera.forward.normalize();
        let right = forward.cross(camera.up).normalize_or_zero();
        debug_assert!(right != Vec3::ZERO, "camera up is parallel to forward");
        let up = right.cross(forward);
        let half_height = (camera.yfov * 0.5).tan();
        let aspect = width as f32 / height as f32;
        PinholeCamera {
            position: camera.position,
            forward,
            right: right * (half_height * aspect),
            up: up * half_height,
            size: Vec2::new(width as f32, height as f32),
        }
    }

    /// Film width in pixels.
    pub fn width(&self) -> u32 {
        self.size.x as u32
    }

    /// Film height in pixels.
    pub fn height(&self) -> u32 {
        self.size.y as u32
    }

    /// The ray through `film`, a position in pixels from the image's top-left corner ((0, 0)
    /// to (width, height)); its direction is unit.
    pub fn ray(&self, film: Vec2) -> Ray {
        let ndc = film / self.size * 2.0 - Vec2::ONE;
        let dir = self.forward + self.right * ndc.x - self.up * ndc.y;
        Ray::new(self.position, dir.normalize())
    }
}

/// A camera for a scene that has none: on the +Z side of the scene's bounding sphere, looking
/// down −Z (glTF's default view direction) at its centre with +Y up and a 45° vertical field of
/// view, far enough away that the whole sphere is in view.
pub fn framing_camera(scene: &Scene) -> Camera {
    let sphere = scene.bounding_sphere();
    let yfov = 45f32.to_radians();
    let distance = sphere.radius / (yfov * 0.5).sin();
    Camera {
        name: "framing".into(),
        position: sphere.center + Vec3::Z * distance,
        forward: -Vec3::Z,
        up: Vec3::Y,
        yfov,
        aspect: None,
    }
}
