//! Orthogonal initialisation (Saxe et al., 2014), drawn from a seeded generator.
//!
//! A rows x cols matrix with orthonormal columns (rows >= cols) or rows (rows < cols), times a
//! gain: a Gaussian matrix orthonormalised by modified Gram-Schmidt, each vector's sign set so
//! that the triangular factor has a positive diagonal (the QR convention that makes the result
//! uniform over orthogonal matrices). Burn's own orthogonal initialiser takes about a minute for
//! the actor's 4800 x 128 input layer on this machine; this takes milliseconds.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// A `rows` x `cols` (semi-)orthogonal matrix times `gain`, row-major.
pub fn orthogonal(rows: usize, cols: usize, gain: f64, rng: &mut ChaCha8Rng) -> Vec<f32> {
    // Orthonormalise `k` vectors of length `len` (the shorter side).
    let (k, len) = if rows >= cols { (cols, rows) } else { (rows, cols) };
    let mut v: Vec<Vec<f64>> = (0..k).map(|_| (0..len).map(|_| rng.sample(StandardNormal)).collect()).collect();
    for i in 0..k {
        for j in 0..i {
            let (done, rest) = v.split_at_mut(i);
            let dot: f64 = done[j].iter().zip(&rest[0]).map(|(a, b)| a * b).sum();
            for (x, q) in rest[0].iter_mut().zip(&done[j]) {
                *x -= dot * q;
            }
        }
        let norm = v[i].iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-12);
        for x in &mut v[i] {
            *x /= norm;
        }
    }
    let mut out = vec![0.0f32; rows * cols];
    for (i, vec) in v.iter().enumerate() {
        for (j, &x) in vec.iter().enumerate() {
            // Vectors are columns when rows >= cols, rows otherwise.
            let (r, c) = if rows >= cols { (j, i) } else { (i, j) };
            out[r * cols + c] = (gain * x) as f32;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;

    #[test]
    fn the_matrix_is_orthogonal_times_the_gain() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for (rows, cols) in [(40, 7), (7, 40), (12, 12)] {
            let m = orthogonal(rows, cols, 2.0, &mut rng);
            // The Gram matrix of the shorter side is 4 I.
            let k = rows.min(cols);
            for a in 0..k {
                for b in 0..k {
                    let dot: f64 = if rows >= cols {
                        (0..rows).map(|r| f64::from(m[r * cols + a]) * f64::from(m[r * cols + b])).sum()
                    } else {
                        (0..cols).map(|c| f64::from(m[a * cols + c]) * f64::from(m[b * cols + c])).sum()
                    };
                    let want = if a == b { 4.0 } else { 0.0 };
                    assert!((dot - want).abs() < 1e-5, "{rows}x{cols}: ({a}, {b}) = {dot}");
                }
            }
        }
        // The same generator state gives the same matrix.
        let a = orthogonal(9, 4, 1.0, &mut ChaCha8Rng::seed_from_u64(1));
        assert_eq!(a, orthogonal(9, 4, 1.0, &mut ChaCha8Rng::seed_from_u64(1)));
    }
}
