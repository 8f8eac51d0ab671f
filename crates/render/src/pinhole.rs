//! The pinhole camera: a position, a yaw about +z from +x, a pitch (positive looks up) and a
//! horizontal field of view. Knows nothing of what carries it.
//!
//! The per-frame basis (forward, right, up scaled by the half-FOV tangents) is computed once per
//! frame so the pixel loop only adds vectors.

use crate::math::V3;

/// A pinhole camera in world axes (z up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pinhole {
    pub position: [f32; 3],
    /// Rotation about +z from +x, radians.
    pub yaw: f32,
    /// Elevation of the view direction, radians; clamped to [−π/2, π/2] when rendering.
    pub pitch: f32,
    /// Horizontal field of view in degrees, (0, 180).
    pub fov_x_deg: f32,
}

/// Per-frame ray set-up: a pixel at normalised image coordinates (u, v) in [−1, 1]² (u right,
/// v up) looks along `forward + u·right + v·up` (right and up pre-scaled by the FOV).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Basis {
    pub origin: V3,
    pub forward: V3,
    pub right: V3,
    pub up: V3,
}

impl Pinhole {
    /// The view basis for an image of `height × width`; non-finite inputs are replaced by zeros
    /// (and the FOV by 60°) so a broken pose still renders something defined.
    pub fn basis(&self, height: usize, width: usize) -> Basis {
        let finite = |v: f32| if v.is_finite() { v } else { 0.0 };
        let origin = V3::new(
            finite(self.position[0]),
            finite(self.position[1]),
            finite(self.position[2]),
        );
        let yaw = finite(self.yaw);
        let half = std::f32::consts::FRAC_PI_2;
        let pitch = finite(self.pitch).clamp(-half, half);
        let fov = if self.fov_x_deg.is_finite() && self.fov_x_deg > 0.0 && self.fov_x_deg < 180.0 {
            self.fov_x_deg
        } else {
            60.0
        };
        let (sy, cy) = yaw.sin_cos();
        let (sp, cp) = pitch.sin_cos();
        let forward = V3::new(cp * cy, cp * sy, sp);
        let right = V3::new(sy, -cy, 0.0);
        let up = right.cross(forward);
        let tx = (fov.to_radians() * 0.5).tan();
        let ty = tx * height.max(1) as f32 / width.max(1) as f32;
        Basis {
            origin,
            forward,
            right: right * tx,
            up: up * ty,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaw_zero_looks_along_x_with_y_to_the_left() {
        let b = Pinhole {
            position: [0.0; 3],
            yaw: 0.0,
            pitch: 0.0,
            fov_x_deg: 90.0,
        }
        .basis(64, 64);
        assert!((b.forward.x - 1.0).abs() < 1e-6);
        // tan(45°) = 1: the right edge of the image looks along (1, −1, 0).
        assert!((b.right.y + 1.0).abs() < 1e-6);
        assert!((b.up.z - 1.0).abs() < 1e-6);
    }

    #[test]
    fn positive_pitch_looks_up_and_yaw_turns_left() {
        let b = Pinhole {
            position: [0.0; 3],
            yaw: std::f32::consts::FRAC_PI_2,
            pitch: 0.5,
            fov_x_deg: 60.0,
        }
        .basis(32, 64);
        assert!(b.forward.z > 0.0 && b.forward.y > 0.0 && b.forward.x.abs() < 1e-6);
        // A 32 × 64 image has half the vertical extent.
        assert!((b.up.length() * 2.0 - b.right.length()).abs() < 1e-5);
        assert!(b.up.dot(b.forward).abs() < 1e-6 && b.right.dot(b.forward).abs() < 1e-6);
    }

    #[test]
    fn non_finite_pose_gives_a_finite_basis() {
        let b = Pinhole {
            position: [f32::NAN, 1.0, f32::INFINITY],
            yaw: f32::NAN,
            pitch: 9.0,
            fov_x_deg: -1.0,
        }
        .basis(8, 8);
        for v in [b.origin, b.forward, b.right, b.up] {
            assert!(v.is_finite());
        }
        assert!(
            (b.forward.z - 1.0).abs() < 1e-6,
            "pitch clamps to straight up"
        );
    }
}
