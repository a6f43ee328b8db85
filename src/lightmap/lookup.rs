//! Reading a baked light map back at a surface point: the renderer's view of the atlas.

use crate::math::Rgb;
use glam::Vec2;

/// Where one triangle lies in the atlas.
#[derive(Clone, Copy, Debug)]
pub struct TriangleUv {
    pub page: u32,
    /// Light-map UVs of the triangle's corners v0, v1, v2 (v = 0 at the top row).
    pub uv: [Vec2; 3],
}

/// A light-map image with the UVs of every light-mapped triangle, sampled bilinearly.
pub struct LightmapLookup {
    width: u32,
    height: u32,
    /// RGBA per texel, all pages, dilated so bilinear taps at chart edges stay on the chart.
    pixels: Vec<[f32; 4]>,
    /// Per scene triangle id; `None` for triangles without a light map.
    triangles: Vec<Option<TriangleUv>>,
}

impl LightmapLookup {
    /// # Panics
    /// If `pixels` is not a whole number of `width × height` pages.
    pub fn new(
        width: u32,
        height: u32,
        pixels: Vec<[f32; 4]>,
        triangles: Vec<Option<TriangleUv>>,
    ) -> LightmapLookup {
        assert!(width > 0 && height > 0 && pixels.len().is_multiple_of((width * height) as usize));
        LightmapLookup {
            width,
            height,
            pixels,
            triangles,
        }
    }

    /// Irradiance (W/m²) stored at barycentrics (b1, b2) of triangle `id` (weights of its v1
    /// and v2), or `None` where the triangle has no light map.
    pub fn irradiance(&self, id: u32, b1: f32, b2: f32) -> Option<Rgb> {
        let t = self.triangles.get(id as usize).copied().flatten()?;
        let uv = t.uv[0] * (1.0 - b1 - b2) + t.uv[1] * b1 + t.uv[2] * b2;
        Some(self.bilinear(t.page, uv))
    }

    fn bilinear(&self, page: u32, uv: Vec2) -> Rgb {
        let (w, h) = (self.width as i64, self.height as i64);
        let x = uv.x * self.width as f32 - 0.5;
        let y = uv.y * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let base = page as usize * (w * h) as usize;
        let (mut sum, mut wsum) = (Rgb::BLACK, 0.0);
        for (dx, dy, wgt) in [
            (0, 0, (1.0 - fx) * (1.0 - fy)),
            (1, 0, fx * (1.0 - fy)),
            (0, 1, (1.0 - fx) * fy),
            (1, 1, fx * fy),
        ] {
            let xi = (x0 as i64 + dx).clamp(0, w - 1);
            let yi = (y0 as i64 + dy).clamp(0, h - 1);
            let p = self.pixels[base + (yi * w + xi) as usize];
            // Taps that fell outside every chart and its dilation carry no light: skip them.
            if p[3] > 0.0 || p[0] != 0.0 || p[1] != 0.0 || p[2] != 0.0 {
                sum += Rgb::new(p[0], p[1], p[2]) * wgt;
                wsum += wgt;
            }
        }
        if wsum > 0.0 {
            sum / wsum
        } else {
            Rgb::BLACK
        }
    }
}
