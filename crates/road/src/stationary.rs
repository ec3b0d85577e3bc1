//! Stationary start of a filter chain: an AR(1) track feeding a few discrete filters.
//!
//! A chain is one AR(1) source `z_{k+1} = rho z_k + q w_k` (the exactly discretised
//! Ornstein-Uhlenbeck track) and a list of [`Biquad`] nodes, each fed by the source or by
//! an earlier node. Its state `x_k = [z_k, states of node 0, node 1, ...]` (the transposed
//! direct form II states before sample `k` is processed) evolves linearly,
//! `x_{k+1} = F x_k + g w_k` with `g = [q, 0, ...]`. The stationary covariance solves the
//! discrete Lyapunov equation `P = F P F^T + g g^T`; it is computed by the doubling
//! iteration `P <- P + A P A^T`, `A <- A^2` (after `j` steps P sums `2^j` terms of the
//! series `sum_k F^k g g^T F^kT`).
//!
//! The source's initial value is drawn first (it belongs to the track's own stream), then
//! the filter states from their distribution conditional on it:
//! mean `P_s0 / P_00 z_0`, covariance `P_ss - P_s0 P_0s / P_00`, through a semidefinite
//! Cholesky factor. The whole chain is then stationary from the first sample: no
//! transient, no warm-up.

use crate::filter::Biquad;
use crate::noise::Normals;

/// Where a node takes its input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Input {
    /// The AR(1) source.
    Source,
    /// The output of an earlier node (its index).
    Node(usize),
}

/// One filter of a chain.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Node {
    pub input: Input,
    pub filter: Biquad,
}

/// Row-major dense square matrix of a small size.
#[derive(Debug, Clone, PartialEq)]
struct Mat {
    n: usize,
    v: Vec<f64>,
}

impl Mat {
    fn zeros(n: usize) -> Self {
        Self {
            n,
            v: vec![0.0; n * n],
        }
    }
    fn at(&self, i: usize, j: usize) -> f64 {
        self.v[i * self.n + j]
    }
    fn set(&mut self, i: usize, j: usize, x: f64) {
        self.v[i * self.n + j] = x;
    }
    fn mul(&self, o: &Mat) -> Mat {
        let n = self.n;
        let mut r = Mat::zeros(n);
        for i in 0..n {
            for k in 0..n {
                let a = self.at(i, k);
                if a != 0.0 {
                    for j in 0..n {
                        r.v[i * n + j] += a * o.at(k, j);
                    }
                }
            }
        }
        r
    }
    /// `self * o * self^T`.
    fn congruence(&self, o: &Mat) -> Mat {
        let ao = self.mul(o);
        let n = self.n;
        let mut r = Mat::zeros(n);
        for i in 0..n {
            for j in 0..n {
                let mut s = 0.0;
                for k in 0..n {
                    s += ao.at(i, k) * self.at(j, k);
                }
                r.set(i, j, s);
            }
        }
        r
    }
    fn max_abs(&self) -> f64 {
        self.v.iter().fold(0.0, |m, x| m.max(x.abs()))
    }
}

/// An AR(1) source and its filters, with the state layout of the module docs.
#[derive(Debug, Clone)]
pub(crate) struct Chain {
    /// AR(1) coefficient `rho = exp(-alpha dx)`.
    pub rho: f64,
    /// Innovation scale `q = sigma sqrt(1 - rho^2)` \[m\].
    pub q: f64,
    /// Stationary standard deviation of the source \[m\].
    pub sigma: f64,
    pub nodes: Vec<Node>,
}

/// Offsets of each node's states in the chain state vector, and the total size.
fn layout(nodes: &[Node]) -> (Vec<usize>, usize) {
    let mut off = Vec::with_capacity(nodes.len());
    let mut n = 1;
    for node in nodes {
        off.push(n);
        n += node.filter.order;
    }
    (off, n)
}

impl Chain {
    /// The number of filter states (deviates [`Chain::initial_states`] draws).
    pub fn state_dimension(&self) -> usize {
        layout(&self.nodes).1 - 1
    }

    /// The transition matrix `F` of the module docs.
    fn transition(&self) -> Mat {
        let (off, n) = layout(&self.nodes);
        let mut f = Mat::zeros(n);
        f.set(0, 0, self.rho);
        // outputs[j]: node j's output y_k as a row vector over x_k.
        let mut outputs: Vec<Vec<f64>> = Vec::with_capacity(self.nodes.len());
        for (j, node) in self.nodes.iter().enumerate() {
            let u: Vec<f64> = match node.input {
                Input::Source => {
                    let mut e = vec![0.0; n];
                    e[0] = 1.0;
                    e
                }
                Input::Node(i) => outputs[i].clone(),
            };
            let [b0, b1, b2] = node.filter.b;
            let [a1, a2] = node.filter.a;
            let o = off[j];
            let mut y: Vec<f64> = u.iter().map(|x| b0 * x).collect();
            if node.filter.order >= 1 {
                y[o] += 1.0;
                for c in 0..n {
                    f.set(o, c, b1 * u[c] - a1 * y[c]);
                }
            }
            if node.filter.order == 2 {
                f.set(o, o + 1, f.at(o, o + 1) + 1.0);
                for c in 0..n {
                    f.set(o + 1, c, b2 * u[c] - a2 * y[c]);
                }
            }
            outputs.push(y);
        }
        f
    }

    /// Stationary covariance of the chain state (discrete Lyapunov, doubling).
    fn stationary_covariance(&self) -> Mat {
        let mut a = self.transition();
        let n = a.n;
        let mut p = Mat::zeros(n);
        p.set(0, 0, self.q * self.q);
        // rho^(2^j) < 1e-30 after j = log2(69 / (1 - rho)) steps; 200 is a safe cap.
        for _ in 0..200 {
            let add = a.congruence(&p);
            let done = add.max_abs() <= 1e-18 * p.max_abs();
            for (x, d) in p.v.iter_mut().zip(&add.v) {
                *x += d;
            }
            if done {
                break;
            }
            a = a.mul(&a);
        }
        p
    }

    /// Draws the filter states conditional on the source's initial value `z0`, from
    /// `rng`; returns one `[s1, s2]` per node.
    pub fn initial_states(&self, z0: f64, rng: &mut impl Normals) -> Vec<[f64; 2]> {
        let (off, n) = layout(&self.nodes);
        let m = n - 1;
        let mut states = vec![[0.0; 2]; self.nodes.len()];
        if m == 0 {
            return states;
        }
        let p = self.stationary_covariance();
        let p00 = p.at(0, 0);
        // Conditional mean and covariance of x[1..] given x[0] = z0.
        let mean: Vec<f64> = (1..n).map(|i| p.at(i, 0) / p00 * z0).collect();
        let mut c = Mat::zeros(m);
        for i in 0..m {
            for j in 0..m {
                c.set(
                    i,
                    j,
                    p.at(i + 1, j + 1) - p.at(i + 1, 0) * p.at(0, j + 1) / p00,
                );
            }
        }
        let l = cholesky_semidefinite(&c);
        let xi: Vec<f64> = (0..m).map(|_| rng.normal()).collect();
        let mut x = mean;
        for (i, xi_sum) in x.iter_mut().enumerate() {
            *xi_sum += (0..=i).map(|k| l.at(i, k) * xi[k]).sum::<f64>();
        }
        for (j, node) in self.nodes.iter().enumerate() {
            for s in 0..node.filter.order {
                states[j][s] = x[off[j] + s - 1];
            }
        }
        states
    }
}

/// Lower Cholesky factor of a symmetric positive semidefinite matrix; a pivot at or below
/// `1e-13` of the largest diagonal entry is treated as zero (its column left zero).
fn cholesky_semidefinite(c: &Mat) -> Mat {
    let n = c.n;
    let scale = (0..n).fold(0.0f64, |m, i| m.max(c.at(i, i).abs()));
    let tol = 1e-13 * scale;
    let mut l = Mat::zeros(n);
    for j in 0..n {
        let mut d = c.at(j, j);
        for k in 0..j {
            d -= l.at(j, k) * l.at(j, k);
        }
        if d <= tol {
            continue;
        }
        let ljj = d.sqrt();
        l.set(j, j, ljj);
        for i in (j + 1)..n {
            let mut s = c.at(i, j);
            for k in 0..j {
                s -= l.at(i, k) * l.at(j, k);
            }
            l.set(i, j, s / ljj);
        }
    }
    l
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::Tf2;
    use crate::rng::NormalStream;

    fn chain() -> Chain {
        let dt = 1e-3;
        let lp = Tf2 {
            num: [1.0, 0.0, 0.0],
            den: [1.0, 0.05, 0.001],
        }
        .bilinear(dt);
        let hp = Tf2 {
            num: [0.0, 0.05, 0.0],
            den: [1.0, 0.05, 0.0],
        }
        .bilinear(dt);
        let rho: f64 = (-0.5f64 * dt).exp();
        Chain {
            rho,
            q: (1.0 - rho * rho).sqrt(),
            sigma: 1.0,
            nodes: vec![
                Node {
                    input: Input::Source,
                    filter: lp,
                },
                Node {
                    input: Input::Node(0),
                    filter: hp,
                },
            ],
        }
    }

    #[test]
    fn lyapunov_solution_is_a_fixed_point() {
        let ch = chain();
        let p = ch.stationary_covariance();
        let f = ch.transition();
        let mut next = f.congruence(&p);
        next.v[0] += ch.q * ch.q;
        for (a, b) in p.v.iter().zip(&next.v) {
            assert!((a - b).abs() < 1e-9 * p.max_abs(), "{a} vs {b}");
        }
        assert!(
            (p.at(0, 0) - 1.0).abs() < 1e-9,
            "source variance {}",
            p.at(0, 0)
        );
    }

    #[test]
    fn stationary_start_has_no_transient() {
        // Average the squared output of the chain at the first sample and after many
        // samples over many realisations: equal within the statistical error.
        let ch = chain();
        let reps = 4000;
        let (mut first, mut later) = (0.0, 0.0);
        for seed in 0..reps {
            let mut rng = NormalStream::new(seed, 0);
            let mut init = NormalStream::new(seed, 2);
            let z0 = ch.sigma * rng.normal();
            let mut z = vec![z0];
            for _ in 1..3000 {
                let prev = z[z.len() - 1];
                z.push(ch.rho * prev + ch.q * rng.normal());
            }
            let st = ch.initial_states(z0, &mut init);
            let y0 = ch.nodes[0].filter.filter(&z, st[0]);
            let y1 = ch.nodes[1].filter.filter(&y0, st[1]);
            first += y1[0] * y1[0];
            later += y1[2999] * y1[2999];
        }
        let (first, later) = (first / reps as f64, later / reps as f64);
        // Relative standard error of a variance from 4000 samples: sqrt(2/4000) = 2.2 %;
        // a missing stationary start would make `first` near zero (states started at 0).
        assert!(
            (first / later - 1.0).abs() < 0.12,
            "first {first} vs later {later}"
        );
    }

    #[test]
    fn semidefinite_cholesky_handles_zero_rows() {
        let mut c = Mat::zeros(3);
        c.set(0, 0, 4.0);
        c.set(0, 2, 2.0);
        c.set(2, 0, 2.0);
        c.set(2, 2, 2.0);
        let l = cholesky_semidefinite(&c);
        let mut llt = Mat::zeros(3);
        for i in 0..3 {
            for j in 0..3 {
                llt.set(i, j, (0..3).map(|k| l.at(i, k) * l.at(j, k)).sum());
            }
        }
        for (a, b) in llt.v.iter().zip(&c.v) {
            assert!((a - b).abs() < 1e-12);
        }
    }
}
