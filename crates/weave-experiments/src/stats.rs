//! Mean and spread over seeds.

/// Mean and sample standard deviation (0 for one value) of the finite values of `xs`; `None`
/// when there are none.
pub fn mean_sd(xs: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    let v: Vec<f64> = xs.into_iter().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let sd = if v.len() > 1 { (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt() } else { 0.0 };
    Some((mean, sd))
}

/// Improvement of `x` over `base` in percent.
pub fn improvement_pct(x: f64, base: f64) -> f64 {
    100.0 * (x - base) / base
}
