//! The paper's published numbers (Yan, Liang, Yang, arXiv 2403.16225, section V), quoted as
//! facts so that the report can set ours beside them.

use crate::benchmarks::Benchmark;

/// Space-mean speed [km/h] and exit flow [veh/(lane h)] of the paper's benchmark table, by
/// penetration rate and benchmark; HDM only at 0 %.
pub const BENCHMARK_TABLE: &[(f64, Benchmark, f64, f64)] = &[
    (0.0, Benchmark::Hdm, 55.45, 1663.0),
    (0.2, Benchmark::HlcL, 56.92, 1677.0),
    (0.2, Benchmark::HlcG, 57.04, 1690.0),
    (0.2, Benchmark::Mpc, 57.97, 1737.0),
    (0.2, Benchmark::BiLevelL, 58.80, 1740.0),
    (0.2, Benchmark::BiLevelG, 60.35, 1743.0),
    (0.4, Benchmark::HlcL, 58.79, 1682.0),
    (0.4, Benchmark::HlcG, 59.02, 1694.0),
    (0.4, Benchmark::Mpc, 60.20, 1762.0),
    (0.4, Benchmark::BiLevelL, 62.02, 1769.0),
    (0.4, Benchmark::BiLevelG, 63.67, 1777.0),
    (0.6, Benchmark::HlcL, 59.79, 1687.0),
    (0.6, Benchmark::HlcG, 60.30, 1707.0),
    (0.6, Benchmark::Mpc, 63.89, 1774.0),
    (0.6, Benchmark::BiLevelL, 64.72, 1780.0),
    (0.6, Benchmark::BiLevelG, 66.39, 1797.0),
    (0.8, Benchmark::HlcL, 63.23, 1735.0),
    (0.8, Benchmark::HlcG, 64.85, 1753.0),
    (0.8, Benchmark::Mpc, 70.80, 1804.0),
    (0.8, Benchmark::BiLevelL, 71.34, 1817.0),
    (0.8, Benchmark::BiLevelG, 74.22, 1860.0),
    (1.0, Benchmark::HlcL, 74.09, 1790.0),
    (1.0, Benchmark::HlcG, 76.17, 1809.0),
    (1.0, Benchmark::Mpc, 80.11, 1860.0),
    (1.0, Benchmark::BiLevelL, 83.15, 1867.0),
    (1.0, Benchmark::BiLevelG, 85.80, 1877.0),
];

/// The paper's (speed, exit flow) of `b` at penetration `p`, if it reports one.
pub fn benchmark(p: f64, b: Benchmark) -> Option<(f64, f64)> {
    BENCHMARK_TABLE.iter().find(|(q, c, _, _)| (q - p).abs() < 1e-9 && *c == b).map(|&(_, _, s, f)| (s, f))
}

/// The paper's trajectory prediction RMSE [m] per predicted step 1..16 (0.2 s each): x and y of
/// Pishgu, GCN-Pishgu and the proposed EvolveGCN model.
pub const PREDICTOR_RMSE: [[f64; 6]; 16] = [
    [0.253, 0.206, 0.191, 0.016, 0.014, 0.012],
    [0.260, 0.218, 0.227, 0.016, 0.014, 0.012],
    [0.288, 0.219, 0.214, 0.016, 0.014, 0.012],
    [0.288, 0.231, 0.201, 0.016, 0.014, 0.012],
    [0.301, 0.245, 0.216, 0.016, 0.014, 0.012],
    [0.316, 0.277, 0.250, 0.016, 0.014, 0.012],
    [0.387, 0.345, 0.311, 0.016, 0.014, 0.013],
    [0.477, 0.434, 0.389, 0.017, 0.014, 0.013],
    [0.586, 0.543, 0.493, 0.017, 0.015, 0.013],
    [0.714, 0.669, 0.611, 0.017, 0.015, 0.013],
    [0.857, 0.811, 0.752, 0.017, 0.015, 0.013],
    [1.017, 0.968, 0.907, 0.017, 0.015, 0.013],
    [1.191, 1.139, 1.082, 0.017, 0.015, 0.014],
    [1.373, 1.322, 1.256, 0.017, 0.016, 0.014],
    [1.570, 1.516, 1.453, 0.018, 0.016, 0.014],
    [1.772, 1.718, 1.661, 0.019, 0.017, 0.015],
];
