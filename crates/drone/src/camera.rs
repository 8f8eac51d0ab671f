//! The camera seam: how the drone environment gets its image, without knowing how it is drawn.
//!
//! [`DroneEnv`](crate::DroneEnv) owns one [`Camera`] per environment (or none, for physics-only
//! runs with a vector-only observation). It calls [`Camera::reset`] once per episode and
//! [`Camera::render`] after every reset and step. The renderer crate implements this trait; until
//! it plugs in, [`BlackCamera`] produces all-zero images of the right shape. Nothing here renders.

use ficl_core::env::EnvError;

/// Produces the drone's camera image. The drone env owns one per environment.
pub trait Camera: Send {
    /// Image (height, width); the image is RGB u8, row-major, h*w*3 bytes.
    fn size(&self) -> (usize, usize);
    /// A new episode: build/refresh the world for this episode seed, goal position and fidelity
    /// index. A fidelity index the camera was not built with is
    /// [`EnvError::UnknownFidelity`], and the camera is left as it was.
    fn reset(&mut self, episode_seed: u64, goal: [f32; 3], fidelity: usize)
        -> Result<(), EnvError>;
    /// Draw the view from the drone pose (world axes: x toward the goal area, y lateral, z up; pitch > 0 looks up; yaw about +z from +x) into `out`.
    fn render(&mut self, position: [f32; 3], pitch: f32, yaw: f32, out: &mut [u8]);
}

/// Builds the camera of environment `index` (so each environment can own its own scene).
pub type CameraFactory<'a> = dyn Fn(usize) -> Box<dyn Camera> + 'a;

/// A camera that sees nothing: every image is one colour (all zeros from [`BlackCamera::new`]).
/// A cheap way to exercise image-shaped pipelines in tests, and, in the sky's colour, the
/// blanked camera a blind-trained student learns with ([`BlackCamera::solid`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BlackCamera {
    height: usize,
    width: usize,
    rgb: [u8; 3],
}

impl BlackCamera {
    pub fn new(height: usize, width: usize) -> Self {
        Self::solid(height, width, [0; 3])
    }

    /// Every pixel `rgb`.
    pub fn solid(height: usize, width: usize, rgb: [u8; 3]) -> Self {
        Self { height, width, rgb }
    }
}

impl Camera for BlackCamera {
    fn size(&self) -> (usize, usize) {
        (self.height, self.width)
    }

    /// Any fidelity index: every level is the same colour.
    fn reset(
        &mut self,
        _episode_seed: u64,
        _goal: [f32; 3],
        _fidelity: usize,
    ) -> Result<(), EnvError> {
        Ok(())
    }

    fn render(&mut self, _position: [f32; 3], _pitch: f32, _yaw: f32, out: &mut [u8]) {
        debug_assert_eq!(out.len(), self.height * self.width * 3);
        for px in out.chunks_exact_mut(3) {
            px.copy_from_slice(&self.rgb);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn black_camera_clears_the_whole_image() {
        let mut cam = BlackCamera::new(2, 3);
        assert_eq!(cam.size(), (2, 3));
        let mut out = vec![7u8; 18];
        cam.reset(1, [45.0, 0.0, 0.0], 0).unwrap();
        cam.render([0.0; 3], 0.0, 0.0, &mut out);
        assert!(out.iter().all(|&b| b == 0));
    }
}
