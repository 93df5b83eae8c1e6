//! The bicycle model linearised around speed v_0, zero heading and zero steering, discretised
//! exactly (zero-order hold) with step dt; the result is time-invariant over the horizon.
//!
//! Continuous: dp_x/dt = v, dp_y/dt = v_0 psi + (l_r / l) v_0 delta_f, dpsi/dt = (v_0 / l) delta_f,
//! dv/dt = a_x, with l = l_f + l_r. The continuous matrix A_c has (A_c)^2 = 0, so
//! A = I + A_c dt and B = (I dt + A_c dt^2 / 2) B_c hold exactly.
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | x = [p_x, p_y, psi, v] | state | m, m, rad, m/s |
//! | u = [a_x, delta_f] | input | m/s^2, rad |
//! | v_0 | linearisation speed (the CAV's current speed) | m/s |

/// x(t+1) = A x(t) + B u(t).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearBicycle {
    pub a: [[f64; 4]; 4],
    pub b: [[f64; 2]; 4],
}

impl LinearBicycle {
    pub fn new(v0: f64, lf: f64, lr: f64, dt: f64) -> Self {
        let l = lf + lr;
        let mut a = [[0.0; 4]; 4];
        for (i, row) in a.iter_mut().enumerate() {
            row[i] = 1.0;
        }
        a[0][3] = dt;
        a[1][2] = v0 * dt;
        // B_c: column a_x -> v; column delta -> p_y (l_r/l v0) and psi (v0/l).
        let bc = [[0.0, 0.0], [0.0, lr / l * v0], [0.0, v0 / l], [1.0, 0.0]];
        // A_c B_c: p_x row gets B_c[v]; p_y row gets v0 * B_c[psi].
        let acbc = [[bc[3][0], bc[3][1]], [v0 * bc[2][0], v0 * bc[2][1]], [0.0, 0.0], [0.0, 0.0]];
        let b = std::array::from_fn(|i| std::array::from_fn(|j| bc[i][j] * dt + acbc[i][j] * dt * dt / 2.0));
        LinearBicycle { a, b }
    }

    /// One step of the linear model.
    pub fn step(&self, x: [f64; 4], u: [f64; 2]) -> [f64; 4] {
        std::array::from_fn(|i| {
            (0..4).map(|k| self.a[i][k] * x[k]).sum::<f64>() + self.b[i][0] * u[0] + self.b[i][1] * u[1]
        })
    }
}
