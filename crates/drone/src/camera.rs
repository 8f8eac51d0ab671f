//! The camera seam: how the drone environment gets its image, without knowing how it is drawn.
//!
//! [`DroneEnv`](crate::DroneEnv) owns one [`Camera`] per environment (or none, for physics-only
//! runs with a vector-only observation). It calls [`Camera::reset`] once per episode and
//! [`Camera::render`] after every reset and step. The renderer crate implements this trait; until
//! it plugs in, [`BlackCamera`] produces all-zero images of the right shape. Nothing here renders.

use ficl_core::env::{EnvError, ImagePlanes, ObsSpec};

/// Produces the drone's camera image. The drone env owns one per environment.
pub trait Camera: Send {
    /// Image (height, width); the image is RGB u8, row-major, h*w*3 bytes, then the planes.
    fn size(&self) -> (usize, usize);
    /// The planes written after RGB (the layout of [`ObsSpec`]); default none.
    fn planes(&self) -> ImagePlanes {
        ImagePlanes::RGB
    }
    /// A new episode: build/refresh the world for this episode seed, goal position and fidelity
    /// index. A fidelity index the camera was not built with is
    /// [`EnvError::UnknownFidelity`], and the camera is left as it was.
    fn reset(&mut self, episode_seed: u64, goal: [f32; 3], fidelity: usize)
        -> Result<(), EnvError>;
    /// Draw the view from the drone pose (world axes: x toward the goal area, y lateral, z up;
    /// pitch > 0 looks up; yaw about +z from +x) into `out`, the whole image of [`ObsSpec`]'s
    /// layout (RGB, then the planes).
    fn render(&mut self, position: [f32; 3], pitch: f32, yaw: f32, out: &mut [u8]);
}

/// Builds the camera of environment `index` (so each environment can own its own scene).
pub type CameraFactory<'a> = dyn Fn(usize) -> Box<dyn Camera> + 'a;

/// A camera that sees nothing: every image is one colour (all zeros from [`BlackCamera::new`]).
/// A cheap way to exercise image-shaped pipelines in tests, and, in the sky's colour, the
/// blanked camera a blind-trained student learns with ([`BlackCamera::solid`]). Its planes, when
/// asked for, say the same: nothing within reach ([`ficl_render::DEPTH_FAR`]), all sky.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BlackCamera {
    height: usize,
    width: usize,
    rgb: [u8; 3],
    planes: ImagePlanes,
}

impl BlackCamera {
    pub fn new(height: usize, width: usize) -> Self {
        Self::solid(height, width, [0; 3])
    }

    /// Every pixel `rgb`.
    pub fn solid(height: usize, width: usize, rgb: [u8; 3]) -> Self {
        Self {
            height,
            width,
            rgb,
            planes: ImagePlanes::RGB,
        }
    }

    /// This camera, writing `planes` after RGB.
    pub fn with_planes(mut self, planes: ImagePlanes) -> Self {
        self.planes = planes;
        self
    }
}

impl Camera for BlackCamera {
    fn size(&self) -> (usize, usize) {
        (self.height, self.width)
    }

    fn planes(&self) -> ImagePlanes {
        self.planes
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
        let spec = ObsSpec {
            vector_len: 0,
            image: Some((self.height, self.width)),
            planes: self.planes,
        };
        debug_assert_eq!(out.len(), spec.image_len());
        for px in out[..spec.rgb_len()].chunks_exact_mut(3) {
            px.copy_from_slice(&self.rgb);
        }
        if let Some(r) = spec.depth_bytes() {
            for d in out[r].chunks_exact_mut(4) {
                d.copy_from_slice(&ficl_render::DEPTH_FAR.to_le_bytes());
            }
        }
        if let Some(r) = spec.segmentation_bytes() {
            out[r].fill(ficl_render::SKY_LABEL);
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

    #[test]
    fn a_blank_camera_s_planes_see_nothing_within_reach_and_only_sky() {
        let planes = ImagePlanes {
            depth: true,
            segmentation: true,
        };
        let mut cam = BlackCamera::solid(2, 3, [1, 2, 3]).with_planes(planes);
        assert_eq!(cam.planes(), planes);
        let mut out = vec![7u8; 6 * (3 + 4 + 1)];
        cam.render([0.0; 3], 0.0, 0.0, &mut out);
        assert!(out[..18].chunks(3).all(|p| p == [1, 2, 3]));
        assert!(out[18..42]
            .chunks(4)
            .all(|d| f32::from_le_bytes(d.try_into().unwrap()) == ficl_render::DEPTH_FAR));
        assert!(out[42..].iter().all(|&c| c == ficl_render::SKY_LABEL));
    }
}
