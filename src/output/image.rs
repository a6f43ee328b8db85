//! The in-memory image that every writer in this module takes.

use super::OutputError;

/// A linear-RGB image with a coverage alpha, row-major with row 0 at the top.
///
/// For a light map, `pixels[y * width + x]` is `[E_r, E_g, E_b, alpha]`: the irradiance E in
/// W/m² (linear RGB, not multiplied by albedo) arriving at the front face of the surface under
/// texel (x, y), and alpha = 1 where a chart covers the texel, 0 where none does (gutter texels
/// filled by dilation keep alpha 0). Texel (x, y) spans glTF UVs u ∈ [x, x+1]/width and
/// v ∈ [y, y+1]/height, since glTF puts v = 0 at the image's top row.
#[derive(Clone, Debug, PartialEq)]
pub struct RgbaImage {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// `width * height` texels, row-major, row 0 at the top.
    pub pixels: Vec<[f32; 4]>,
}

impl RgbaImage {
    /// An image of `width` × `height` texels, all `[0, 0, 0, 0]` (black, uncovered).
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            pixels: vec![[0.0; 4]; width as usize * height as usize],
        }
    }

    /// Wraps row-major `pixels` (row 0 at the top) as a `width` × `height` image.
    ///
    /// Fails with [`OutputError::ImageSize`] when `pixels.len() != width * height`.
    pub fn from_pixels(
        width: u32,
        height: u32,
        pixels: Vec<[f32; 4]>,
    ) -> Result<Self, OutputError> {
        if pixels.len() != width as usize * height as usize {
            return Err(OutputError::ImageSize {
                width,
                height,
                len: pixels.len(),
            });
        }
        Ok(Self {
            width,
            height,
            pixels,
        })
    }

    /// The texel in column `x`, row `y` (row 0 at the top).
    ///
    /// # Panics
    /// When `x >= width` or `y >= height`.
    pub fn pixel(&self, x: u32, y: u32) -> [f32; 4] {
        assert!(
            x < self.width && y < self.height,
            "texel ({x}, {y}) outside {}×{}",
            self.width,
            self.height
        );
        self.pixels[y as usize * self.width as usize + x as usize]
    }

    /// Mutable access to the texel in column `x`, row `y` (row 0 at the top).
    ///
    /// # Panics
    /// When `x >= width` or `y >= height`.
    pub fn pixel_mut(&mut self, x: u32, y: u32) -> &mut [f32; 4] {
        assert!(
            x < self.width && y < self.height,
            "texel ({x}, {y}) outside {}×{}",
            self.width,
            self.height
        );
        &mut self.pixels[y as usize * self.width as usize + x as usize]
    }

    /// Checks that `pixels` holds `width * height` texels (the fields are public).
    pub(crate) fn check_size(&self) -> Result<(), OutputError> {
        if self.pixels.len() != self.width as usize * self.height as usize {
            return Err(OutputError::ImageSize {
                width: self.width,
                height: self.height,
                len: self.pixels.len(),
            });
        }
        Ok(())
    }
}
