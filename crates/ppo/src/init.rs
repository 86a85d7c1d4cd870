//! stable-baselines3's initialisation: orthogonal weights (PyTorch `nn.init.orthogonal_`) with a
//! gain per layer, zero biases.

use rand::Rng;

use berteam_kernels::mlp::Mlp;

/// A standard normal draw (Box–Muller).
fn normal(rng: &mut impl Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Orthonormal columns of a Gaussian `rows × cols` matrix (`rows ≥ cols`), row-major: the `Q`
/// of its QR decomposition with a positive diagonal of `R`, as PyTorch's sign correction gives.
fn orthonormal_columns(rows: usize, cols: usize, rng: &mut impl Rng) -> Vec<f64> {
    let mut q: Vec<f64> = (0..rows * cols).map(|_| normal(rng)).collect();
    for j in 0..cols {
        // Modified Gram–Schmidt, twice for numerical orthogonality.
        for _ in 0..2 {
            for i in 0..j {
                let dot: f64 = (0..rows).map(|r| q[r * cols + i] * q[r * cols + j]).sum();
                for r in 0..rows {
                    q[r * cols + j] -= dot * q[r * cols + i];
                }
            }
        }
        let norm = (0..rows)
            .map(|r| q[r * cols + j].powi(2))
            .sum::<f64>()
            .sqrt();
        for r in 0..rows {
            q[r * cols + j] /= norm;
        }
    }
    q
}

/// Initialises layer `l` of `mlp`: an orthogonal weight times `gain`, a zero bias.
///
/// PyTorch's weight is `[out][in]`; it has orthonormal columns when `out ≥ in` and orthonormal
/// rows otherwise. The crate stores the transpose `[in][out]`.
pub fn orthogonal_layer(mlp: &mut Mlp, l: usize, gain: f64, rng: &mut impl Rng) {
    let s = mlp.layer(l);
    let (rows, cols) = (s.n_out.max(s.n_in), s.n_out.min(s.n_in));
    let q = orthonormal_columns(rows, cols, rng);
    for i in 0..s.n_in {
        for o in 0..s.n_out {
            // out ≥ in: W[o][i] = Q[o][i]; out < in: W = Qᵀ, W[o][i] = Q[i][o].
            let v = if s.n_out >= s.n_in {
                q[o * cols + i]
            } else {
                q[i * cols + o]
            };
            mlp.params[s.w + i * s.n_out + o] = (v * gain) as f32;
        }
    }
    mlp.params[s.b..s.b + s.n_out].fill(0.0);
}

/// SB3's `ActorCriticPolicy` initialisation of one network: hidden layers with gain √2, the
/// output layer with `output_gain` (0.01 for the action head, 1 for the value head).
pub fn sb3_init(mlp: &mut Mlp, output_gain: f64, rng: &mut impl Rng) {
    let last = mlp.layers() - 1;
    for l in 0..=last {
        let gain = if l == last {
            output_gain
        } else {
            std::f64::consts::SQRT_2
        };
        orthogonal_layer(mlp, l, gain, rng);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn weights_are_orthogonal_with_the_gain() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for (n_in, n_out) in [(45, 64), (64, 64), (64, 17), (64, 1)] {
            let mut m = Mlp::zeros(&[n_in, n_out]);
            orthogonal_layer(&mut m, 0, 2.0, &mut rng);
            let w = |i: usize, o: usize| m.params[i * n_out + o] as f64;
            // The smaller dimension's vectors are orthonormal (scaled by the gain).
            let (outer, inner) = (n_in.min(n_out), n_in.max(n_out));
            for a in 0..outer {
                for b in 0..outer {
                    let dot: f64 = (0..inner)
                        .map(|k| {
                            if n_out >= n_in {
                                w(a, k) * w(b, k)
                            } else {
                                w(k, a) * w(k, b)
                            }
                        })
                        .sum();
                    let want = if a == b { 4.0 } else { 0.0 };
                    assert!((dot - want).abs() < 1e-5, "{n_in}x{n_out} ({a},{b}): {dot}");
                }
            }
            assert!(m.params[n_in * n_out..].iter().all(|&b| b == 0.0));
        }
    }
}
