/// A decoded material texture in linear RGBA (colour textures are sRGB-decoded on load).
#[derive(Clone, Debug)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    /// Row-major texels, row 0 at the image's top (glTF's v = 0).
    pub texels: Vec<[f32; 4]>,
}

impl Texture {
    /// Bilinear lookup with repeat wrapping at glTF texture coordinate `uv`.
    pub fn sample(&self, uv: glam::Vec2) -> [f32; 4] {
        let (w, h) = (self.width as i64, self.height as i64);
        let x = uv.x * self.width as f32 - 0.5;
        let y = uv.y * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let texel = |ix: i64, iy: i64| {
            let (ix, iy) = (ix.rem_euclid(w), iy.rem_euclid(h));
            self.texels[(iy * w + ix) as usize]
        };
        let (x0, y0) = (x0 as i64, y0 as i64);
        let (a, b, c, d) = (
            texel(x0, y0),
            texel(x0 + 1, y0),
            texel(x0, y0 + 1),
            texel(x0 + 1, y0 + 1),
        );
        std::array::from_fn(|k| {
            (a[k] * (1.0 - fx) + b[k] * fx) * (1.0 - fy) + (c[k] * (1.0 - fx) + d[k] * fx) * fy
        })
    }
}
