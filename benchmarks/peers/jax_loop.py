"""The paper's closed loop in JAX: ``lax.scan`` over the periods, ``vmap`` over robots.

A Monte Carlo study as a JAX user would write it: one step function (the
controller of eqs. 11, 12, 16, 18, 24, 25, 34, 9 at ``t_k``, forward Euler of
its states, eqs. 10, 24, 35, and classical RK4 of the plant, eqs. 1, 5, 8,
with the saturated torque (6) held), scanned over the ``n_steps`` periods and
mapped over a batch of K robots whose true mass, yaw inertia and initial pose
come from a seeded draw. The controller's model stays nominal, as in
``omnictrl``'s studies. No log: the scan carries what a study needs per lane
(the RMS tracking error over the trailing window, the largest tracking error
and torque, the smallest barrier margin and whether the constraints held),
and returns it with the final state.

Runs in float64 (``jax_enable_x64``) or float32. JAX is imported on first
use; without it the functions exit with a one-line message saying how to
install it.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .params import LoopParams, loop_params, plant_terms

INSTALL = 'jax is needed for this benchmark: pip install "jax[cpu]>=0.4.30"'

#: The study's perturbations: true mass and yaw inertia +-30 %, initial pose +-0.05.
SPREAD = {"m": 0.3, "Iv": 0.3, "q": 0.05}


def _jax() -> Any:
    """Import JAX with float64 enabled (exits with a message without it)."""
    try:
        import jax  # optional: imported on first use
    except ImportError:
        raise SystemExit(INSTALL) from None
    jax.config.update("jax_enable_x64", True)
    return jax


@dataclass(frozen=True)
class Batch:
    """The perturbed robots of a study, one lane each.

    Attributes
    ----------
    configs : list of dict
        The core config dict of each lane (true plant perturbed, model nominal).
    a : ndarray, shape (K, 3)
        ``a1, a2, a3`` of each lane's true plant.
    B : ndarray, shape (K, 3, 3)
        Input matrix of each lane's true plant.
    q0 : ndarray, shape (K, 3)
        Initial pose of each lane.
    """

    configs: list[dict[str, Any]]
    a: NDArray[np.float64]
    B: NDArray[np.float64]
    q0: NDArray[np.float64]


def draw_batch(config: dict[str, Any], k: int, *, seed: int = 0) -> Batch:
    """Draw K perturbed robots (uniform: ``m``, ``Iv`` +-30 %, ``q(0)`` +-0.05).

    Parameters
    ----------
    config : dict
        The nominal core config dict.
    k : int
        Number of lanes.
    seed : int
        Seed of ``numpy.random.default_rng``.

    Returns
    -------
    Batch
    """
    rng = np.random.default_rng(seed)
    nominal = dict(config.get("model") or config["plant"])
    configs, a, B, q0 = [], [], [], []
    for _ in range(k):
        cfg = copy.deepcopy(config)
        cfg["model"] = dict(nominal)
        for key in ("m", "Iv"):
            cfg["plant"][key] = float(nominal[key]) * (1.0 + rng.uniform(-1.0, 1.0) * SPREAD[key])
        q = np.asarray(config["initial"]["q"], dtype=np.float64)
        q = q + rng.uniform(-SPREAD["q"], SPREAD["q"], size=3)
        cfg["initial"]["q"] = [float(v) for v in q]
        a1, a2, a3, b = plant_terms(cfg["plant"])
        configs.append(cfg)
        a.append((a1, a2, a3))
        B.append(b)
        q0.append(q)
    return Batch(configs=configs, a=np.array(a), B=np.array(B), q0=np.array(q0))


def _make_run(p: LoopParams, dtype: Any, rms_window: float, trace: bool) -> Any:
    """Build the jitted, lane-mapped study function for the shared parameters ``p``."""
    jax = _jax()
    jnp = jax.numpy

    def cst(v: Any) -> Any:
        return jnp.asarray(v, dtype=dtype)

    k1, k2, b1, b2 = cst(p.k1), cst(p.k2), cst(p.b1), cst(p.b2)
    L1, L2 = cst(p.L1), cst(p.L2)
    r1, r2, rho, rho_w = cst(p.r1), cst(p.r2), cst(p.rho), cst(p.rho_w)
    centres, width = cst(p.centres), cst(p.width)
    tau_min, tau_max = cst(p.tau_min), cst(p.tau_max)
    B_model, B_inv = cst(p.B_model), cst(p.B_inv)
    ref_amp, ref_omega, ref_phase = cst(p.ref_amp), cst(p.ref_omega), cst(p.ref_phase)
    ref_offset = cst(p.ref_offset)
    dist_amp, dist_omega = cst(p.dist_amp), cst(p.dist_omega)
    dist_phase, dist_bias = cst(p.dist_phase), cst(p.dist_bias)
    V0, beta10, beta20 = cst(p.V0), cst(p.beta10), cst(p.beta20)
    dt, clip = cst(p.dt), cst(p.clip)
    h = cst(p.dt / p.substeps)
    n, substeps = p.n_steps, p.substeps
    window_steps = min(n, round(rms_window / p.dt))
    k0 = n - window_steps  # first row of the trailing window

    def rot_t(th: Any, v: Any) -> Any:  # S(theta)^T v
        c, s = jnp.cos(th), jnp.sin(th)
        return jnp.stack([c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]])

    def rot(th: Any, v: Any) -> Any:  # S(theta) v
        c, s = jnp.cos(th), jnp.sin(th)
        return jnp.stack([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])

    def barrier(e: Any, b: Any) -> tuple[Any, Any, Any]:  # h (18), lambda (16), cos^2
        lim = (1.0 - clip) * b
        eb = jnp.clip(e, -lim, lim)
        v = math.pi * eb * eb / (b * b)
        cos2 = jnp.cos(0.5 * v) ** 2
        small = jnp.abs(v) < 1e-8
        sinc = jnp.where(small, 1.0, jnp.sin(v) / jnp.where(small, 1.0, v))
        return 0.5 * eb * sinc, eb / cos2, cos2

    def reference(t: Any) -> tuple[Any, Any]:
        arg = ref_omega * t + ref_phase
        return ref_amp * jnp.sin(arg) + ref_offset, ref_amp * ref_omega * jnp.cos(arg)

    def virtual(x: Any, qr: Any, qr_dot: Any, beta1: Any) -> tuple[Any, Any, Any]:
        e1 = x[:3] - qr - beta1  # (11)
        h1, lam1, _ = barrier(e1, b1)
        alpha = rot_t(x[2], -k1 * h1 + qr_dot - L1 * beta1)  # (18)
        return e1, lam1, alpha

    def controller(x: Any, ctrl: tuple[Any, ...], t: Any) -> dict[str, Any]:
        beta1, beta2, xi1, xi2, W = ctrl
        qr, qr_dot = reference(t)
        e1, lam1, alpha = virtual(x, qr, qr_dot, beta1)
        e2 = x[3:] - alpha - beta2  # (12)
        h2, lam2, cos2_e2 = barrier(e2, b2)
        s = jnp.sign(xi1 - alpha)
        xi1_dot = -r1 * jnp.sqrt(jnp.abs(xi1 - alpha)) * s + xi2  # (24)
        xi2_dot = -r2 * s
        phi = jnp.exp(-jnp.sum((x[3:][None, :] - centres) ** 2, axis=1) / (width * width))  # (9)
        X = cos2_e2 * rot_t(x[2], lam1)  # (25), non-singular cross term
        u = -k2 * h2 - X - L2 * beta2 - W @ phi + xi1_dot - 1.5 * lam2  # (25), (34)
        tau_cmd = B_inv @ u
        tau = jnp.clip(tau_cmd, tau_min, tau_max)  # (6)
        return {
            "err": x[:3] - qr,
            "e1": e1,
            "e2": e2,
            "lam2": lam2,
            "phi": phi,
            "xi1_dot": xi1_dot,
            "xi2_dot": xi2_dot,
            "tau": tau,
            "dtau": tau_cmd - tau,  # (7)
        }

    def plant_rhs(x: Any, t: Any, bt: Any, a: Any) -> Any:
        V = x[3:]
        d = dist_amp * jnp.sin(dist_omega * t + dist_phase) + dist_bias
        drift = jnp.stack(
            [a[0] * V[0] + a[1] * V[2] * V[1], a[0] * V[1] - a[1] * V[2] * V[0], a[2] * V[2]]
        )
        return jnp.concatenate([rot(x[2], V), drift + bt + d])  # (1), (5), (8)

    def lane(a: Any, B: Any, q0: Any) -> dict[str, Any]:
        x0 = jnp.concatenate([q0, V0])
        qr0, qr_dot0 = reference(cst(0.0))
        alpha0 = virtual(x0, qr0, qr_dot0, beta10)[2]
        ctrl0 = (beta10, beta20, alpha0, jnp.zeros(3, dtype), jnp.zeros((3, len(p.centres)), dtype))
        zero3 = jnp.zeros(3, dtype)
        acc0 = (zero3, zero3, zero3, cst(jnp.inf), jnp.asarray(True))

        def accumulate(acc: tuple[Any, ...], terms: dict[str, Any], weight: Any) -> tuple:
            sq, err_max, tau_max_abs, margin_min, held = acc
            err = terms["err"]
            m1, m2 = b1 - jnp.abs(terms["e1"]), b2 - jnp.abs(terms["e2"])
            margin = jnp.minimum(jnp.min(m1), jnp.min(m2))
            return (
                sq + weight * err * err,
                jnp.maximum(err_max, jnp.abs(err)),
                jnp.maximum(tau_max_abs, jnp.abs(terms["tau"])),
                jnp.minimum(margin_min, margin),
                held & (margin > 0.0),
            )

        def step(carry: tuple[Any, ...], k: Any) -> tuple[tuple[Any, ...], Any]:
            x, ctrl, acc = carry
            t = k.astype(dtype) * dt
            terms = controller(x, ctrl, t)
            weight = jnp.where(k > k0, dt, jnp.where(k == k0, 0.5 * dt, 0.0))
            acc = accumulate(acc, terms, weight)
            beta1, beta2, xi1, xi2, W = ctrl
            beta1_dot = -L1 * beta1 + rot(x[2], beta2)  # (10)
            beta2_dot = -L2 * beta2 + B_model @ terms["dtau"]  # (10)
            W_dot = rho * (terms["lam2"][:, None] * terms["phi"][None, :] - rho_w * W)  # (35)
            ctrl = (
                beta1 + dt * beta1_dot,
                beta2 + dt * beta2_dot,
                xi1 + dt * terms["xi1_dot"],
                xi2 + dt * terms["xi2_dot"],
                W + dt * W_dot,
            )
            bt = B @ terms["tau"]
            for j in range(substeps):  # RK4 with sat(tau) held
                t0 = t + j * h
                s1 = plant_rhs(x, t0, bt, a)
                s2 = plant_rhs(x + 0.5 * h * s1, t0 + 0.5 * h, bt, a)
                s3 = plant_rhs(x + 0.5 * h * s2, t0 + 0.5 * h, bt, a)
                s4 = plant_rhs(x + h * s3, t0 + h, bt, a)
                x = x + h / 6.0 * (s1 + 2.0 * s2 + 2.0 * s3 + s4)
            out = (carry[0][:3], terms["tau"]) if trace else None
            return (x, ctrl, acc), out

        (x, ctrl, acc), ys = jax.lax.scan(step, (x0, ctrl0, acc0), jnp.arange(n))
        last = controller(x, ctrl, cst(n) * dt)  # the row of t_n
        sq, err_max, tau_max_abs, margin_min, held = accumulate(acc, last, 0.5 * dt)
        span = window_steps * dt
        rms = jnp.sqrt(sq / span) if window_steps > 0 else jnp.abs(last["err"])
        result = {
            "x": x,
            "beta1": ctrl[0],
            "beta2": ctrl[1],
            "rms_error_last": rms,
            "tracking_error_max_abs": err_max,
            "tau_max_abs": tau_max_abs,
            "margin_min": margin_min,
            "constraint_held": held,
        }
        if trace:
            result["q"] = jnp.concatenate([ys[0], x[None, :3]])
            result["tau"] = jnp.concatenate([ys[1], last["tau"][None, :]])
        return result

    return jax.jit(jax.vmap(lane))


class Study:
    """A compiled batch study of one nominal config, in one float type.

    Parameters
    ----------
    config : dict
        The nominal core config dict.
    dtype : {"float64", "float32"}
        Float type of the whole loop.
    duration : float, optional
        Overrides ``config["sim"]["duration"]`` (s).
    rms_window : float
        Trailing window of the RMS error (s).
    trace : bool
        Also return the pose and torque of every row (for the check).
    """

    def __init__(
        self,
        config: dict[str, Any],
        dtype: str = "float64",
        *,
        duration: float | None = None,
        rms_window: float = 10.0,
        trace: bool = False,
    ) -> None:
        jax = _jax()
        self.dtype = jax.numpy.dtype(dtype)
        self.params = loop_params(config, duration=duration)
        self._run = _make_run(self.params, self.dtype, rms_window, trace)
        self._compiled: Any = None

    def _args(self, batch: Batch) -> tuple[Any, ...]:
        jnp = _jax().numpy
        return (
            jnp.asarray(batch.a, self.dtype),
            jnp.asarray(batch.B, self.dtype),
            jnp.asarray(batch.q0, self.dtype),
        )

    def compile(self, batch: Batch) -> float:
        """Trace and compile for the shape of ``batch``; return the wall time, s."""
        start = time.perf_counter()
        self._compiled = self._run.lower(*self._args(batch)).compile()
        return time.perf_counter() - start

    def __call__(self, batch: Batch) -> dict[str, NDArray[Any]]:
        """Run every lane of ``batch``; return the per-lane results as numpy arrays."""
        jax = _jax()
        run = self._compiled if self._compiled is not None else self._run
        out = jax.block_until_ready(run(*self._args(batch)))
        return {key: np.asarray(value) for key, value in out.items()}
