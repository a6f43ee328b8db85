//! Dilation: fills the empty texels around charts from their covered
//! neighbours, so bilinear filtering at a chart's edge never reads an empty
//! texel.

/// Fills uncovered texels next to covered ones, `passes` rings deep.
///
/// `pixels` holds one or more `width × height` pages, row-major. A texel is
/// covered when its alpha is at least 0.5 (bakes write 1 for covered texels, 0
/// for the rest). Each pass gives every still-empty texel with a covered or
/// already-filled 8-neighbour the average colour of those neighbours. Filled
/// texels keep alpha 0, so the output still tells baked texels from filled
/// ones. Pages never bleed into each other. `settings.padding` passes fill the
/// whole gutter between two charts of an atlas (they are at least twice the
/// padding apart); bilinear filtering needs one.
///
/// # Panics
/// If `pixels.len()` is not a multiple of `width × height`.
pub fn dilate(width: u32, height: u32, pixels: &mut [[f32; 4]], passes: u32) {
    let (w, h) = (width as usize, height as usize);
    let page = w * h;
    if page == 0 {
        return;
    }
    assert!(
        pixels.len().is_multiple_of(page),
        "dilate: {} pixels are not whole {width} × {height} pages",
        pixels.len()
    );
    for pixels in pixels.chunks_exact_mut(page) {
        let mut filled: Vec<bool> = pixels.iter().map(|p| p[3] >= 0.5).collect();
        let mut fill = Vec::new();
        for _ in 0..passes {
            fill.clear();
            for y in 0..h {
                for x in 0..w {
                    if filled[y * w + x] {
                        continue;
                    }
                    let mut sum = [0.0f32; 3];
                    let mut count = 0u32;
                    for ny in y.saturating_sub(1)..(y + 2).min(h) {
                        for nx in x.saturating_sub(1)..(x + 2).min(w) {
                            if filled[ny * w + nx] {
                                let p = pixels[ny * w + nx];
                                sum = [sum[0] + p[0], sum[1] + p[1], sum[2] + p[2]];
                                count += 1;
                            }
                        }
                    }
                    if count > 0 {
                        let c = count as f32;
                        fill.push((y * w + x, [sum[0] / c, sum[1] / c, sum[2] / c]));
                    }
                }
            }
            if fill.is_empty() {
                break;
            }
            for &(i, [r, g, b]) in &fill {
                pixels[i] = [r, g, b, 0.0];
                filled[i] = true;
            }
        }
    }
}
