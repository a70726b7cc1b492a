//! Gaussian RBF network with sigma-modification, eqs. (9) and (35).
//!
//! The network approximates the unknown drift `G(V) = A1 V + F(V)`
//! (Assumption 3) axis by axis: `G_i ≈ W_i^T phi(x)` (9), with the Gaussian
//! basis `phi_j(x) = exp(-|x - c_j|² / sigma²)` and the adaptive law
//! `W_i' = rho (lambda2_i phi - rho_w W_i)` (35). The input `x` is the body
//! velocity `V`, the signal the drift depends on.

use crate::error::{positive, Error};
use crate::lanes::{gather, gather_n, gather_rows, Lane, LaneMask};
use crate::linalg::cast3;
use crate::linalg::Vec3;
use crate::real::cast;
use crate::real::Real;

/// Centres `c_j = (c0 + j d)(1, 1, 1)` on the diagonal with uniform spacing
/// (the paper's layout): the basis then follows a two-term recurrence.
///
/// With `s = x0 + x1 + x2` and `κ = 1/sigma²`, the exponent
/// `E_j = -κ |x - c_j 1|²` is quadratic in j, so
/// `phi_{j+1} = phi_j r_j`, `r_j = exp(κ d (2 s - 6 c_j - 3 d))` and
/// `r_{j+1} = r_j g` with the constant `g = exp(-6 κ d²)`: two `exp` per
/// evaluation instead of one per node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiagonalGrid<T> {
    /// First centre (on every axis).
    pub c0: T,
    /// Spacing of the centres.
    pub d: T,
    /// `exp(-6 κ d²)`, the ratio of successive `r_j`.
    pub g: T,
}

/// Largest exponent magnitude for which the recurrence is used; beyond it
/// (an input far outside the centres) the basis is evaluated node by node,
/// so nothing underflows or overflows.
pub const RECURRENCE_EXPONENT_LIMIT: f64 = 30.0;

/// The network's parameters (the block owns them; the controller stores
/// them once, inside its [`Rbf`]).
///
/// Keys (`serde`): `rbf` (default `true`), `rbf_nodes`, `rbf_centres`
/// (one `[vx, vy, w]` per node) or, when it is absent or null,
/// `rbf_centre_range` (`[lo, hi]` of uniform centres), `rbf_width`, `rho`
/// and `rho_w`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RbfParams<T, const N: usize> {
    /// Whether the network (9)(35) is used (an ablation switch).
    pub enabled: bool,
    /// Number of active nodes, `1..=N`.
    pub nodes: usize,
    /// Centres (only the first `nodes` are used), in m/s, m/s, rad/s.
    pub centres: [Vec3<T>; N],
    /// Width `sigma > 0`, same units as the centres.
    pub width: T,
    /// Adaptation gain `rho > 0` of (35), 1/s.
    pub rho: T,
    /// Sigma-modification (leakage) gain `rho_w >= 0` of (35), dimensionless.
    pub rho_w: T,
}

impl<T: Real, const N: usize> RbfParams<T, N> {
    /// The paper's network: 11 nodes (or `N` if fewer) uniform on `[-1, 1]`,
    /// `sigma = 2`, `rho = rho_w = 2`.
    pub fn paper() -> Self {
        let nodes = PAPER_NODES.min(N);
        RbfParams {
            enabled: true,
            nodes,
            centres: Rbf::<T, N>::uniform_centres(nodes, T::lit(PAPER_CENTRE_RANGE.0), T::lit(PAPER_CENTRE_RANGE.1)),
            width: T::lit(2.0),
            rho: T::lit(2.0),
            rho_w: T::lit(2.0),
        }
    }
}

#[cfg(feature = "serde")]
crate::keys::via_keys!(RbfParams, RbfKeys, const N);

/// The keys of [`RbfParams`].
#[cfg(feature = "serde")]
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(bound(serialize = "T: serde::Serialize", deserialize = "T: serde::Deserialize<'de> + Real"))]
struct RbfKeys<T, const N: usize> {
    rbf: Option<bool>,
    rbf_nodes: usize,
    rbf_centres: Option<crate::keys::Rows<Vec3<T>, N>>,
    rbf_centre_range: Option<[T; 2]>,
    rbf_width: T,
    rho: T,
    rho_w: T,
}

#[cfg(feature = "serde")]
impl<T: Real, const N: usize> RbfKeys<T, N> {
    fn from_block(p: &RbfParams<T, N>) -> Self {
        let (lo, hi) = (T::lit(PAPER_CENTRE_RANGE.0), T::lit(PAPER_CENTRE_RANGE.1));
        let uniform = p.centres == Rbf::<T, N>::uniform_centres(p.nodes, lo, hi);
        RbfKeys {
            rbf: Some(p.enabled),
            rbf_nodes: p.nodes,
            rbf_centres: (!uniform).then_some(crate::keys::Rows { rows: p.centres, len: p.nodes }),
            rbf_centre_range: Some([lo, hi]),
            rbf_width: p.width,
            rho: p.rho,
            rho_w: p.rho_w,
        }
    }

    fn into_block<E: serde::de::Error>(self) -> Result<RbfParams<T, N>, E> {
        let nodes = self.rbf_nodes;
        let centres = match self.rbf_centres {
            Some(c) if c.len != nodes => {
                return Err(E::custom(Error::WrongCount {
                    field: "controller.rbf_centres",
                    given: c.len,
                    items: "centres",
                    per: "rbf_nodes",
                    expected: nodes,
                }))
            }
            Some(c) => c.rows,
            None => {
                let [lo, hi] = crate::keys::need(self.rbf_centre_range, "rbf_centre_range")?;
                Rbf::<T, N>::uniform_centres(nodes, lo, hi)
            }
        };
        Ok(RbfParams {
            enabled: self.rbf.unwrap_or(true),
            nodes,
            centres,
            width: self.rbf_width,
            rho: self.rho,
            rho_w: self.rho_w,
        })
    }
}

/// Node count of the paper's network.
pub const PAPER_NODES: usize = 11;

/// Interval `[lo, hi]` of the paper's uniform centres ("uniformly
/// distributed in [-1, 1]"), m/s, m/s, rad/s on every axis.
pub const PAPER_CENTRE_RANGE: (f64, f64) = (-1.0, 1.0);

/// A fixed-capacity Gaussian RBF network with `nodes <= N` active nodes.
///
/// Capacity `N` is a compile-time constant so that no step allocates; the
/// node count is chosen at run time up to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rbf<T, const N: usize> {
    params: RbfParams<T, N>,
    grid: Option<DiagonalGrid<T>>,
    /// `1 / sigma²`, 1 / (input unit)².
    inv_width2: T,
}

/// Weights `W` of the network: `w[i][j]` is the weight of node j on axis i.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RbfWeights<T, const N: usize> {
    /// Weight rows, one per output axis; entries past the node count stay 0.
    pub w: [[T; N]; 3],
}

impl<T: Real, const N: usize> Default for RbfWeights<T, N> {
    fn default() -> Self {
        RbfWeights { w: [[T::zero(); N]; 3] }
    }
}

/// Basis values `phi_j(x)`, `j < nodes`.
pub type Basis<T, const N: usize> = [T; N];

impl<T: Real, const N: usize> Rbf<T, N> {
    /// Centres `c_j = (c, c, c)` with `c` uniform on `[lo, hi]`, the paper's
    /// choice ("uniformly distributed in [-1, 1]").
    pub fn uniform_centres(nodes: usize, lo: T, hi: T) -> [Vec3<T>; N] {
        let mut centres = [[T::zero(); 3]; N];
        let n = nodes.min(N);
        for (j, c) in centres.iter_mut().enumerate().take(n) {
            let s = if n > 1 { T::lit(j as f64) / T::lit((n - 1) as f64) } else { T::lit(0.5) };
            let v = lo + (hi - lo) * s;
            *c = [v, v, v];
        }
        centres
    }

    /// Builds the network; `nodes` in `1..=N`, `width`, `rho` > 0, `rho_w >= 0`,
    /// finite centres. Errors name `controller.rbf_nodes`, `controller.rbf_width`, ….
    pub fn new(params: RbfParams<T, N>) -> Result<Self, Error> {
        let RbfParams { nodes, centres, width, rho, rho_w, .. } = params;
        if nodes == 0 || nodes > N {
            return Err(Error::OutOfRange {
                field: "controller.rbf_nodes",
                index: None,
                value: nodes as f64,
                allowed: "1 to the network capacity (64 in the default build)",
            });
        }
        positive("controller.rbf_width", None, width.to_f64_lossless())?;
        positive("controller.rho", None, rho.to_f64_lossless())?;
        crate::error::non_negative("controller.rho_w", None, rho_w.to_f64_lossless())?;
        for (j, c) in centres.iter().enumerate().take(nodes) {
            for &x in c {
                crate::error::finite("controller.rbf_centres", Some(j), x.to_f64_lossless())?;
            }
        }
        let inv_width2 = T::one() / (width * width);
        let grid = Self::detect_grid(nodes, &centres, inv_width2);
        Ok(Rbf { params, grid, inv_width2 })
    }

    /// Recognises centres on the diagonal with uniform spacing.
    fn detect_grid(nodes: usize, centres: &[Vec3<T>; N], inv_width2: T) -> Option<DiagonalGrid<T>> {
        if nodes < 2 {
            return None;
        }
        let c0 = centres[0][0];
        let d = (centres[nodes - 1][0] - c0) / T::lit((nodes - 1) as f64);
        let scale = c0.abs().max(centres[nodes - 1][0].abs()).max(T::min_positive_value());
        let tol = T::lit(64.0) * T::epsilon() * scale;
        for (j, c) in centres.iter().enumerate().take(nodes) {
            let want = c0 + d * T::lit(j as f64);
            if (c[0] - want).abs() > tol || (c[1] - c[0]).abs() > tol || (c[2] - c[0]).abs() > tol {
                return None;
            }
        }
        Some(DiagonalGrid { c0, d, g: (T::lit(-6.0) * inv_width2 * d * d).exp() })
    }
}

impl<L: Lane, const N: usize> Rbf<L, N> {
    /// The networks of the runs `blocks`, one lane each (the lanes past them
    /// repeat the last); whether the network is used, its node count and
    /// whether its centres are a grid are the first run's (the batch checks
    /// that they are shared).
    pub fn gather(like: L, blocks: &[&Rbf<L::Scalar, N>]) -> Self {
        let n = blocks.len();
        let p = |r: usize| &blocks[r].params;
        let zero = <L::Scalar as Real>::lit(0.0);
        let grid = |r: usize| blocks[r].grid.map_or([zero; 3], |g| [g.c0, g.d, g.g]);
        let [c0, d, g] = gather_n(like, n, grid);
        Rbf {
            params: RbfParams {
                enabled: p(0).enabled,
                nodes: p(0).nodes,
                centres: gather_rows(like, n, |r| p(r).centres),
                width: gather(like, n, |r| p(r).width),
                rho: gather(like, n, |r| p(r).rho),
                rho_w: gather(like, n, |r| p(r).rho_w),
            },
            grid: blocks[0].grid.map(|_| DiagonalGrid { c0, d, g }),
            inv_width2: gather(like, n, |r| blocks[r].inv_width2),
        }
    }

    /// The parameters the network was built from.
    pub fn params(&self) -> &RbfParams<L, N> {
        &self.params
    }

    /// The diagonal grid the centres lie on, if they do (the basis then
    /// follows the recurrence).
    pub fn grid(&self) -> Option<DiagonalGrid<L>> {
        self.grid
    }

    /// `1 / sigma²`, 1/(m/s)².
    pub fn inv_width2(&self) -> L {
        self.inv_width2
    }

    /// Whether the network is used (see [`RbfParams::enabled`]).
    #[inline(always)]
    pub fn enabled(&self) -> bool {
        self.params.enabled
    }

    /// Number of active nodes.
    pub fn nodes(&self) -> usize {
        self.params.nodes
    }

    /// Centre of node `j`.
    pub fn centre(&self, j: usize) -> Vec3<L> {
        self.params.centres[j]
    }

    /// Evaluates the basis `phi_j(x) = exp(-|x - c_j|² / sigma²)` into `phi`.
    #[cfg_attr(not(debug_assertions), inline(always))]
    #[cfg_attr(debug_assertions, inline)]
    pub fn basis(&self, x: &Vec3<L>, phi: &mut Basis<L, N>) {
        if let Some(grid) = self.grid {
            let k = self.inv_width2;
            let (two, six, three) = (k.lit(2.0), k.lit(6.0), k.lit(3.0));
            let (d0, d1, d2) = (x[0] - grid.c0, x[1] - grid.c0, x[2] - grid.c0);
            let e0 = -(d0 * d0 + d1 * d1 + d2 * d2) * k; // E_0
            let a0 = k * grid.d * (two * (x[0] + x[1] + x[2]) - six * grid.c0 - three * grid.d);
            let lim = k.lit(RECURRENCE_EXPONENT_LIMIT);
            let ok = e0.gt(-lim) & a0.abs().lt(lim);
            if ok.any() {
                let mut p = e0.exp(); // phi_0
                let mut r = a0.exp(); // r_0
                for v in phi.iter_mut().take(self.params.nodes) {
                    *v = p; // phi_j
                    p = p * r; // phi_{j+1} = phi_j r_j
                    r = r * grid.g; // r_{j+1} = r_j g
                }
                if ok.all() {
                    return;
                }
            }
            // The lanes whose exponents are out of the recurrence's range, node by node.
            let mut direct = [k; N];
            self.basis_direct(x, &mut direct);
            for (v, &dv) in phi.iter_mut().zip(direct.iter()).take(self.params.nodes) {
                *v = L::select(ok, *v, dv);
            }
            return;
        }
        self.basis_direct(x, phi);
    }

    /// The basis node by node (any centres).
    #[inline(always)]
    pub fn basis_direct(&self, x: &Vec3<L>, phi: &mut Basis<L, N>) {
        for (p, c) in phi.iter_mut().zip(self.params.centres.iter()).take(self.params.nodes) {
            let d0 = x[0] - c[0];
            let d1 = x[1] - c[1];
            let d2 = x[2] - c[2];
            *p = (-(d0 * d0 + d1 * d1 + d2 * d2) * self.inv_width2).exp(); // phi_j(x)
        }
    }

    /// Network output `Ĝ_i = W_i^T phi` (9).
    #[inline(always)]
    pub fn output(&self, w: &RbfWeights<L, N>, phi: &Basis<L, N>) -> Vec3<L> {
        let zero = self.inv_width2.lit(0.0);
        let mut g = [zero; 3];
        // Node by node, the three axes' sums side by side (each summed in
        // node order, as an axis alone would be).
        for (j, p) in phi.iter().enumerate().take(self.params.nodes) {
            for (gi, wi) in g.iter_mut().zip(w.w.iter()) {
                *gi = *gi + wi[j] * *p; // (9) W_i^T phi
            }
        }
        g
    }

    /// Forward-Euler step of the adaptive law (35):
    /// `W_i += dt rho (lambda2_i phi - rho_w W_i)`.
    #[inline(always)]
    pub fn adapt(&self, w: &mut RbfWeights<L, N>, phi: &Basis<L, N>, lambda2: &Vec3<L>, dt: L) {
        let g = dt * self.params.rho;
        let rho_w = self.params.rho_w;
        let n = self.params.nodes.min(N);
        // Four nodes at a time, then the rest: the nodes are independent, and
        // a loop of a few nodes (the paper's 11) is otherwise too short for
        // the compiler's vectorised loop.
        let (phi4, phi_rest) = phi[..n].as_chunks::<4>();
        for (wi, &l) in w.w.iter_mut().zip(lambda2.iter()) {
            let (w4, w_rest) = wi[..n].as_chunks_mut::<4>();
            for (a4, p4) in w4.iter_mut().zip(phi4) {
                for (a, p) in a4.iter_mut().zip(p4) {
                    *a = *a + g * (l * *p - rho_w * *a); // (35)
                }
            }
            for (a, p) in w_rest.iter_mut().zip(phi_rest) {
                *a = *a + g * (l * *p - rho_w * *a); // (35)
            }
        }
    }
}

impl<T: Real, const N: usize> RbfParams<T, N> {
    /// The same network in another float type.
    pub fn cast<U: Real>(&self) -> RbfParams<U, N> {
        let mut centres = [[U::zero(); 3]; N];
        for (dst, src) in centres.iter_mut().zip(self.centres.iter()) {
            *dst = cast3(src);
        }
        RbfParams {
            enabled: self.enabled,
            nodes: self.nodes,
            centres,
            width: cast(self.width),
            rho: cast(self.rho),
            rho_w: cast(self.rho_w),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> Rbf<f64, 16> {
        Rbf::new(RbfParams::paper()).unwrap()
    }

    fn with(nodes: usize, centres: [Vec3<f64>; 16], width: f64) -> RbfParams<f64, 16> {
        RbfParams { nodes, centres, width, ..RbfParams::paper() }
    }

    #[test]
    fn centres_are_uniform() {
        let r = paper();
        assert_eq!(r.centre(0), [-1.0; 3]);
        assert!((r.centre(5)[1]).abs() < 1e-15);
        assert_eq!(r.centre(10), [1.0; 3]);
        assert!((r.centre(1)[2] + 0.8).abs() < 1e-15);
    }

    #[test]
    fn basis_against_hand_computation() {
        let r = paper();
        let mut phi = [0.0; 16];
        let x = [0.1, 0.1, 0.1];
        r.basis(&x, &mut phi);
        // node 0: c = (-1,-1,-1): |x-c|^2 = 3 * 1.1^2 = 3.63; / sigma^2 = 4
        assert!((phi[0] - (-3.63f64 / 4.0).exp()).abs() < 1e-15);
        // node 5: c = 0: |x|^2 = 0.03
        assert!((phi[5] - (-0.03f64 / 4.0).exp()).abs() < 1e-15);
        assert_eq!(phi[11], 0.0, "inactive nodes stay zero");
    }

    #[test]
    fn grid_recurrence_matches_direct_evaluation() {
        let r = paper();
        assert!(r.grid.is_some());
        for x in [[0.1, 0.1, 0.1], [-0.7, 0.3, 1.9], [2.0, -2.0, 0.5], [0.0; 3], [9.0, 9.0, 9.0]] {
            let (mut a, mut b) = ([0.0; 16], [0.0; 16]);
            r.basis(&x, &mut a);
            r.basis_direct(&x, &mut b);
            for j in 0..11 {
                assert!((a[j] - b[j]).abs() <= 1e-13 * b[j].max(1e-300), "x = {x:?}, j = {j}: {} vs {}", a[j], b[j]);
            }
        }
        // Centres off the diagonal are not a grid.
        let mut c = Rbf::<f64, 16>::uniform_centres(11, -1.0, 1.0);
        c[3][1] = 0.0;
        assert!(Rbf::new(with(11, c, 2.0)).unwrap().grid.is_none());
    }

    #[test]
    fn adaptive_law_and_output() {
        let r = paper();
        let mut w = RbfWeights::<f64, 16>::default();
        let mut phi = [0.0; 16];
        r.basis(&[0.0; 3], &mut phi);
        r.adapt(&mut w, &phi, &[1.0, -2.0, 0.0], 0.01);
        // From W = 0: W_i = dt rho lambda2_i phi.
        assert!((w.w[0][5] - 0.02 * phi[5]).abs() < 1e-15);
        assert!((w.w[1][3] + 0.04 * phi[3]).abs() < 1e-15);
        assert_eq!(w.w[2][3], 0.0);
        let g = r.output(&w, &phi);
        let want: f64 = (0..11).map(|j| 0.02 * phi[j] * phi[j]).sum();
        assert!((g[0] - want).abs() < 1e-15);
        // Leakage alone decays W: lambda2 = 0.
        let before = w.w[0][5];
        r.adapt(&mut w, &phi, &[0.0; 3], 0.01);
        assert!((w.w[0][5] - before * (1.0 - 0.01 * 2.0 * 2.0)).abs() < 1e-15);
    }

    #[test]
    fn rejects_bad_configuration() {
        let c = Rbf::<f64, 16>::uniform_centres(11, -1.0, 1.0);
        assert_eq!(Rbf::new(with(0, c, 2.0)).unwrap_err().field(), "controller.rbf_nodes");
        assert_eq!(Rbf::new(with(17, c, 2.0)).unwrap_err().field(), "controller.rbf_nodes");
        assert_eq!(Rbf::new(with(11, c, 0.0)).unwrap_err().field(), "controller.rbf_width");
    }
}
