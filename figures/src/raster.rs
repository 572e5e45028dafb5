//! Rasterising gridded values into the pixels of a plotting area: each pixel takes the
//! value of the grid cell (or sample) nearest to its centre, one pass over the pixels.

/// For each of `pixels` pixels along an axis of `cells` uniform cells, the cell under the
/// pixel's centre.
pub(crate) fn uniform_index(pixels: u32, cells: usize) -> Vec<usize> {
    (0..pixels)
        .map(|p| {
            let c = ((p as f64 + 0.5) * cells as f64 / pixels as f64) as usize;
            c.min(cells - 1)
        })
        .collect()
}

/// For each of `pixels` pixels spanning `[lo, hi]` along an axis sampled at the ascending
/// `coords`, the sample nearest to the pixel's centre.
pub(crate) fn nearest_index(pixels: u32, lo: f64, hi: f64, coords: &[f64]) -> Vec<usize> {
    (0..pixels)
        .map(|p| {
            let v = lo + (p as f64 + 0.5) / pixels as f64 * (hi - lo);
            let k = coords.partition_point(|&c| c < v);
            match k {
                0 => 0,
                k if k == coords.len() => k - 1,
                k if v - coords[k - 1] <= coords[k] - v => k - 1,
                k => k,
            }
        })
        .collect()
}

/// An RGB image, row-major from the top, whose pixel `(px, py)` is `colour(cols[px],
/// rows[py])`.
pub(crate) fn image(
    cols: &[usize],
    rows: &[usize],
    colour: impl Fn(usize, usize) -> [u8; 3],
) -> Vec<u8> {
    let mut rgb = Vec::with_capacity(cols.len() * rows.len() * 3);
    for &r in rows {
        for &c in cols {
            rgb.extend_from_slice(&colour(c, r));
        }
    }
    rgb
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_cells_cover_the_pixels_in_order() {
        assert_eq!(uniform_index(4, 2), vec![0, 0, 1, 1]);
        assert_eq!(uniform_index(2, 4), vec![1, 3]);
    }

    #[test]
    fn the_nearest_sample_is_taken() {
        assert_eq!(
            nearest_index(4, 0.0, 4.0, &[0.0, 1.0, 4.0]),
            vec![0, 1, 1, 2]
        );
        assert_eq!(nearest_index(1, 0.0, 1.0, &[0.5]), vec![0]);
    }
}
