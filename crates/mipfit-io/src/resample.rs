//! Resampling a one-channel map to another size: the separable triangle (tent) filter.
//!
//! Based on: the triangle filter as `image`'s `imageops::resize` defines it
//! (`FilterType::Triangle`), which `mipfit gltf` used on its RGBA8 images before this function
//! existed. Per axis of source size `n` and target size `m`, with `r = n/m` and support
//! `s = max(r, 1)`: target texel `o` takes the source texels `i` whose centres lie within `s`
//! of its centre `c = (o + ½) r`, weighted `1 − |i + ½ − c| / s` and normalized over the taps
//! that exist (edges clamp). Upsampling (`r < 1`) is thus bilinear interpolation between texel
//! centres; downsampling widens the tent to the footprint, so every source texel contributes.
//! Computed in `f64` on the values as they are (no quantization, no clamping to `[0, 1]`:
//! float maps keep their range; the weights are non-negative, so the result stays within the
//! input's range).
//!
//! Used where a glTF material's `metallicRoughnessTexture` has another size than its normal
//! texture (three.js #20138): both `mipfit gltf` and the renderers' reading of a glTF mesh's
//! own material ([`crate::MapSize::Resample`]) resample its roughness with [`resample`].

/// `values` (`width × height`, row-major) resampled to `new_width × new_height` (module doc).
/// Equal sizes return a copy.
///
/// # Panics
/// If `values.len() != width × height` or a size is 0.
pub fn resample(
    values: &[f32],
    width: u32,
    height: u32,
    new_width: u32,
    new_height: u32,
) -> Vec<f32> {
    assert!(width > 0 && height > 0 && new_width > 0 && new_height > 0);
    assert_eq!(values.len(), width as usize * height as usize);
    if (width, height) == (new_width, new_height) {
        return values.to_vec();
    }
    let (w, h, nw) = (width as usize, height as usize, new_width as usize);
    // Rows first: h × nw, then columns: nh × nw.
    let xs = taps(width, new_width);
    let mut rows = vec![0.0f64; h * nw];
    for y in 0..h {
        let src = &values[y * w..(y + 1) * w];
        for (o, (first, weights)) in xs.iter().enumerate() {
            rows[y * nw + o] = weights
                .iter()
                .enumerate()
                .map(|(k, &wt)| wt * src[first + k] as f64)
                .sum();
        }
    }
    let ys = taps(height, new_height);
    let mut out = Vec::with_capacity(nw * new_height as usize);
    for (first, weights) in &ys {
        for x in 0..nw {
            let v: f64 = weights
                .iter()
                .enumerate()
                .map(|(k, &wt)| wt * rows[(first + k) * nw + x])
                .sum();
            out.push(v as f32);
        }
    }
    out
}

/// Per target texel of one axis: the first source texel and the normalized weights from it.
fn taps(n: u32, m: u32) -> Vec<(usize, Vec<f64>)> {
    let r = n as f64 / m as f64;
    let support = r.max(1.0);
    (0..m)
        .map(|o| {
            let c = (o as f64 + 0.5) * r;
            let first = ((c - support).floor().max(0.0) as usize).min(n as usize - 1);
            let last = ((c + support).ceil() as usize).clamp(first + 1, n as usize);
            let mut weights: Vec<f64> = (first..last)
                .map(|i| (1.0 - ((i as f64 + 0.5 - c) / support).abs()).max(0.0))
                .collect();
            let sum: f64 = weights.iter().sum();
            if sum > 0.0 {
                weights.iter_mut().for_each(|w| *w /= sum);
            } else {
                // Unreachable for n, m ≥ 1 (the nearest centre is within the support); kept
                // total: the nearest texel.
                weights = vec![1.0];
            }
            (first, weights)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn upsampling_by_two_interpolates_between_centres() {
        // 2 → 4: target centres at source coordinates 0.25, 0.75, 1.25, 1.75 (texel centres
        // at 0.5, 1.5): clamped, ¾·a + ¼·b, ¼·a + ¾·b, clamped.
        let v = resample(&[0.0, 1.0], 2, 1, 4, 1);
        let want = [0.0, 0.25, 0.75, 1.0];
        for (a, b) in v.iter().zip(want) {
            assert!((a - b).abs() < 1e-7, "{v:?}");
        }
    }

    #[test]
    fn downsampling_keeps_constants_and_means_of_ramps() {
        let c = resample(&[0.3; 12], 4, 3, 2, 1);
        assert!(c.iter().all(|&x| (x - 0.3).abs() < 1e-7), "{c:?}");
        // A linear ramp gives its value at a target centre whose tent (half-width r) stays
        // inside the map: 12 → 3, r = 4, texel 1's centre at 6 sees texels 2..10.
        let ramp: Vec<f32> = (0..12).map(|x| x as f32 + 0.5).collect();
        let d = resample(&ramp, 12, 1, 3, 1);
        assert!((d[1] - 6.0).abs() < 1e-5, "{d:?}");
        // Where it does, the clamped tent leans inwards: 8 → 2 (centres 2 and 6).
        let ramp: Vec<f32> = (0..8).map(|x| x as f32 + 0.5).collect();
        let d = resample(&ramp, 8, 1, 2, 1);
        assert!(d[0] > 2.0 && d[1] < 6.0 && d[0] < d[1], "{d:?}");
        // Values outside [0, 1] are kept (float maps).
        let f = resample(&[2.0, 4.0], 2, 1, 1, 1);
        assert!((f[0] - 3.0).abs() < 1e-6, "{f:?}");
    }

    #[test]
    fn equal_sizes_are_a_copy() {
        let v = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
        assert_eq!(resample(&v, 3, 2, 3, 2), v);
    }

    /// The definition is `image`'s triangle filter: on 8-bit data the two agree within the
    /// 8-bit rounding of `image`'s result (it was `mipfit gltf`'s resampler before this one).
    #[test]
    fn agrees_with_image_triangle_filter() {
        let (w, h) = (7u32, 5u32);
        let src = image::GrayImage::from_fn(w, h, |x, y| image::Luma([(x * 37 + y * 91) as u8]));
        let values: Vec<f32> = src.pixels().map(|p| p[0] as f32).collect();
        for (nw, nh) in [(16, 16), (3, 2), (14, 3), (1, 1)] {
            let ours = resample(&values, w, h, nw, nh);
            let theirs =
                image::imageops::resize(&src, nw, nh, image::imageops::FilterType::Triangle);
            for (a, b) in ours.iter().zip(theirs.pixels()) {
                assert!(
                    (a - b[0] as f32).abs() <= 0.5 + 1e-3,
                    "{nw}x{nh}: ours {a}, image's {}",
                    b[0]
                );
            }
        }
    }
}
