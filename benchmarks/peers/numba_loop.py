"""The paper's closed loop written with Numba, as a user would write it.

One ``@numba.njit`` function holds the whole sampled-data loop: the state in
small arrays, a loop over the controller periods, and every row written into
a preallocated ``(n_steps + 1, 66)`` array with the native core's columns
(:data:`COLUMNS`, the order of ``omnictrl._core.columns()``). Per period it
does what ``docs/equations.md`` describes: the controller reads ``q_k, V_k``
and the reference at ``t_k``, computes the torque (eqs. 11, 12, 16, 18, 24,
25, 34, 9) and advances its own states by forward Euler (eqs. 10, 24, 35);
the plant (eqs. 1, 5, 8) is integrated over the period by classical RK4 with
the saturated torque (6) held and the disturbance evaluated at the stage
times.

Numba is imported on first use; without it :func:`simulate` exits with a
one-line message saying how to install it.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .params import loop_params

AXES = ("x", "y", "theta")
WHEELS = ("1", "2", "3")


def _axes(prefix: str) -> tuple[str, ...]:
    return tuple(f"{prefix}_{a}" for a in AXES)


#: Log columns, in the order of the native core's table.
COLUMNS: tuple[str, ...] = (
    *("t", "x", "y", "theta", "vx", "vy", "omega"),
    *("x_ref", "y_ref", "theta_ref", "dx_ref", "dy_ref", "dtheta_ref"),
    *(name for p in ("vr", "e1", "e2", "alpha", "alpha_dot") for name in _axes(p)),
    *(name for p in ("lambda1", "lambda2", "nn", "beta1", "beta2") for name in _axes(p)),
    *(name for p in ("margin1", "margin2") for name in _axes(p)),
    *(f"{p}_{w}" for p in ("tau_cmd", "tau", "sat") for w in WHEELS),
    *("d_x", "d_y", "d_theta", "constraint_ok", "input_ok"),
    *_axes("unmet"),
)

INSTALL = 'numba is needed for this benchmark: pip install "numba>=0.60"'


def _loop(
    a1: float,
    a2: float,
    a3: float,
    B: NDArray[np.float64],
    B_model: NDArray[np.float64],
    B_inv: NDArray[np.float64],
    k1: NDArray[np.float64],
    k2: NDArray[np.float64],
    b1: NDArray[np.float64],
    b2: NDArray[np.float64],
    L1: NDArray[np.float64],
    L2: NDArray[np.float64],
    r1: float,
    r2: float,
    rho: float,
    rho_w: float,
    centres: NDArray[np.float64],
    width: float,
    tau_min: NDArray[np.float64],
    tau_max: NDArray[np.float64],
    clip: float,
    ref_amp: NDArray[np.float64],
    ref_omega: NDArray[np.float64],
    ref_phase: NDArray[np.float64],
    ref_offset: NDArray[np.float64],
    dist_amp: NDArray[np.float64],
    dist_omega: NDArray[np.float64],
    dist_phase: NDArray[np.float64],
    dist_bias: NDArray[np.float64],
    q0: NDArray[np.float64],
    V0: NDArray[np.float64],
    beta10: NDArray[np.float64],
    beta20: NDArray[np.float64],
    dt: float,
    substeps: int,
    n_steps: int,
    log: NDArray[np.float64],
) -> None:
    """The closed loop; fills ``log`` (``n_steps + 1`` rows of :data:`COLUMNS`)."""
    n_nodes = centres.shape[0]
    x = np.empty(6)
    x[:3] = q0
    x[3:] = V0
    beta1 = beta10.copy()
    beta2 = beta20.copy()
    xi1 = np.zeros(3)
    xi2 = np.zeros(3)
    W = np.zeros((3, n_nodes))
    qr = np.empty(3)
    qr_dot = np.empty(3)
    e1 = np.empty(3)
    e2 = np.empty(3)
    lam1 = np.empty(3)
    lam2 = np.empty(3)
    cos2_e2 = np.empty(3)
    h1 = np.empty(3)
    h2 = np.empty(3)
    alpha = np.empty(3)
    xi1_dot = np.empty(3)
    xi2_dot = np.empty(3)
    phi = np.empty(n_nodes)
    nn = np.empty(3)
    u = np.empty(3)
    tau_cmd = np.empty(3)
    tau = np.empty(3)
    dtau = np.empty(3)
    beta1_dot = np.empty(3)
    beta2_dot = np.empty(3)
    w = np.empty(3)
    k = np.empty((4, 6))
    xs = np.empty(6)
    h = dt / substeps

    for step in range(n_steps + 1):
        t = step * dt
        # reference and its analytic derivative
        for i in range(3):
            arg = ref_omega[i] * t + ref_phase[i]
            qr[i] = ref_amp[i] * math.sin(arg) + ref_offset[i]
            qr_dot[i] = ref_amp[i] * ref_omega[i] * math.cos(arg)
        c, s = math.cos(x[2]), math.sin(x[2])
        # (11), (16), (18): position error, barrier terms, virtual control
        for i in range(3):
            e1[i] = x[i] - qr[i] - beta1[i]
            lim = (1.0 - clip) * b1[i]
            eb = min(max(e1[i], -lim), lim)
            v = math.pi * eb * eb / (b1[i] * b1[i])
            cv = math.cos(0.5 * v)
            lam1[i] = eb / (cv * cv)
            h1[i] = 0.5 * eb * (1.0 if abs(v) < 1e-8 else math.sin(v) / v)
            w[i] = -k1[i] * h1[i] + qr_dot[i] - L1[i] * beta1[i]
        if step == 0:
            # xi1(0) = alpha(0): the differentiator starts without a transient
            xi1[0] = c * w[0] + s * w[1]
            xi1[1] = -s * w[0] + c * w[1]
            xi1[2] = w[2]
        alpha[0] = c * w[0] + s * w[1]  # S^T w
        alpha[1] = -s * w[0] + c * w[1]
        alpha[2] = w[2]
        # (12), (16), (24): velocity error, its barrier terms, Levant differentiator
        for i in range(3):
            e2[i] = x[3 + i] - alpha[i] - beta2[i]
            lim = (1.0 - clip) * b2[i]
            eb = min(max(e2[i], -lim), lim)
            v = math.pi * eb * eb / (b2[i] * b2[i])
            cv = math.cos(0.5 * v)
            cos2_e2[i] = cv * cv
            lam2[i] = eb / (cv * cv)
            h2[i] = 0.5 * eb * (1.0 if abs(v) < 1e-8 else math.sin(v) / v)
            dev = xi1[i] - alpha[i]
            sgn = 1.0 if dev > 0.0 else (-1.0 if dev < 0.0 else 0.0)
            xi1_dot[i] = -r1 * math.sqrt(abs(dev)) * sgn + xi2[i]
            xi2_dot[i] = -r2 * sgn
        # (9): RBF network on V
        for j in range(n_nodes):
            d2 = 0.0
            for i in range(3):
                dv = x[3 + i] - centres[j, i]
                d2 += dv * dv
            phi[j] = math.exp(-d2 / (width * width))
        for i in range(3):
            acc = 0.0
            for j in range(n_nodes):
                acc += W[i, j] * phi[j]
            nn[i] = acc
        # (25), (34): torque, with the non-singular cross term cos^2(.) S^T lambda1
        st_lam1_0 = c * lam1[0] + s * lam1[1]
        st_lam1_1 = -s * lam1[0] + c * lam1[1]
        st_lam1 = (st_lam1_0, st_lam1_1, lam1[2])
        for i in range(3):
            X = cos2_e2[i] * st_lam1[i]
            u[i] = -k2[i] * h2[i] - X - L2[i] * beta2[i] - nn[i] + xi1_dot[i] - 1.5 * lam2[i]
        for i in range(3):
            tau_cmd[i] = B_inv[i, 0] * u[0] + B_inv[i, 1] * u[1] + B_inv[i, 2] * u[2]
            tau[i] = min(max(tau_cmd[i], tau_min[i]), tau_max[i])  # (6)
            dtau[i] = tau_cmd[i] - tau[i]  # (7)
        # the row of t_k
        row = log[step]
        row[0] = t
        ok_c = True
        ok_i = True
        for i in range(3):
            row[1 + i] = x[i]
            row[4 + i] = x[3 + i]
            row[7 + i] = qr[i]
            row[10 + i] = qr_dot[i]
            row[16 + i] = e1[i]
            row[19 + i] = e2[i]
            row[22 + i] = alpha[i]
            row[25 + i] = xi1_dot[i]
            row[28 + i] = lam1[i]
            row[31 + i] = lam2[i]
            row[34 + i] = nn[i]
            row[37 + i] = beta1[i]
            row[40 + i] = beta2[i]
            m1 = b1[i] - abs(e1[i])
            m2 = b2[i] - abs(e2[i])
            row[43 + i] = m1
            row[46 + i] = m2
            ok_c = ok_c and m1 > 0.0 and m2 > 0.0
            ok_i = ok_i and math.isfinite(x[i]) and math.isfinite(x[3 + i])
            row[49 + i] = tau_cmd[i]
            row[52 + i] = tau[i]
            row[55 + i] = 1.0 if (tau_cmd[i] > tau_max[i] or tau_cmd[i] < tau_min[i]) else 0.0
            row[58 + i] = dist_amp[i] * math.sin(dist_omega[i] * t + dist_phase[i]) + dist_bias[i]
            # the demand the torque leaves unmet, u - B sat(tau) (the model's B)
            row[63 + i] = u[i] - (
                B_model[i, 0] * tau[0] + B_model[i, 1] * tau[1] + B_model[i, 2] * tau[2]
            )
        row[13] = c * qr_dot[0] + s * qr_dot[1]  # vr = S^T q_r'
        row[14] = -s * qr_dot[0] + c * qr_dot[1]
        row[15] = qr_dot[2]
        row[61] = 1.0 if ok_c else 0.0
        row[62] = 1.0 if ok_i else 0.0
        if step == n_steps:
            break
        # (10), (24), (35): forward Euler of the controller's states
        for i in range(3):
            beta2_dot[i] = -L2[i] * beta2[i] + (
                B_model[i, 0] * dtau[0] + B_model[i, 1] * dtau[1] + B_model[i, 2] * dtau[2]
            )
        beta1_dot[0] = -L1[0] * beta1[0] + c * beta2[0] - s * beta2[1]
        beta1_dot[1] = -L1[1] * beta1[1] + s * beta2[0] + c * beta2[1]
        beta1_dot[2] = -L1[2] * beta1[2] + beta2[2]
        for i in range(3):
            beta1[i] += dt * beta1_dot[i]
            beta2[i] += dt * beta2_dot[i]
            xi1[i] += dt * xi1_dot[i]
            xi2[i] += dt * xi2_dot[i]
            for j in range(n_nodes):
                W[i, j] += dt * rho * (lam2[i] * phi[j] - rho_w * W[i, j])
        # (1), (5), (8): RK4 of the plant with sat(tau) held
        bt0 = B[0, 0] * tau[0] + B[0, 1] * tau[1] + B[0, 2] * tau[2]
        bt1 = B[1, 0] * tau[0] + B[1, 1] * tau[1] + B[1, 2] * tau[2]
        bt2 = B[2, 0] * tau[0] + B[2, 1] * tau[1] + B[2, 2] * tau[2]
        for sub in range(substeps):
            t0 = t + sub * h
            for stage in range(4):
                if stage == 0:
                    ts, frac = t0, 0.0
                elif stage == 3:
                    ts, frac = t0 + h, h
                else:
                    ts, frac = t0 + 0.5 * h, 0.5 * h
                for j in range(6):
                    xs[j] = x[j] if stage == 0 else x[j] + frac * k[stage - 1, j]
                cs, sn = math.cos(xs[2]), math.sin(xs[2])
                vx, vy, om = xs[3], xs[4], xs[5]
                k[stage, 0] = cs * vx - sn * vy
                k[stage, 1] = sn * vx + cs * vy
                k[stage, 2] = om
                d0 = dist_amp[0] * math.sin(dist_omega[0] * ts + dist_phase[0]) + dist_bias[0]
                d1 = dist_amp[1] * math.sin(dist_omega[1] * ts + dist_phase[1]) + dist_bias[1]
                d2 = dist_amp[2] * math.sin(dist_omega[2] * ts + dist_phase[2]) + dist_bias[2]
                k[stage, 3] = a1 * vx + a2 * om * vy + bt0 + d0
                k[stage, 4] = a1 * vy - a2 * om * vx + bt1 + d1
                k[stage, 5] = a3 * om + bt2 + d2
            for j in range(6):
                x[j] += h / 6.0 * (k[0, j] + 2.0 * k[1, j] + 2.0 * k[2, j] + k[3, j])


@functools.cache
def compiled() -> Callable[..., None]:
    """The jitted loop (Numba imported here; exits with a message without it)."""
    try:
        import numba  # optional: imported on first use
    except ImportError:
        raise SystemExit(INSTALL) from None
    return numba.njit(cache=False)(_loop)


def compile_seconds(config: dict[str, Any]) -> float:
    """Compile the loop (a one-step run) and return the wall time it took, s."""
    start = time.perf_counter()
    simulate(config, duration=float(config["sim"]["dt"]))
    return time.perf_counter() - start


def simulate(config: dict[str, Any], *, duration: float | None = None) -> NDArray[np.float64]:
    """Run the closed loop of a core config dict with the jitted loop.

    Parameters
    ----------
    config : dict
        The native core's config dict (``Scenario.to_config()``).
    duration : float, optional
        Overrides ``config["sim"]["duration"]`` (s).

    Returns
    -------
    ndarray, shape (n_steps + 1, len(COLUMNS))
        The log, row ``k`` at ``t_k = k dt`` (the core's layout).
    """
    p = loop_params(config, duration=duration)
    log = np.empty((p.n_steps + 1, len(COLUMNS)))
    compiled()(*p.as_tuple(), log)
    return log
