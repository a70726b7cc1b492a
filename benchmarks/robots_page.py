"""The robots page's data and text: what ``benchmarks/robots.py`` measures
(:class:`Study`, :class:`Row`), the settings it runs (robots, limits,
allocations, the failing wheel) and ``docs/robots.md`` written from them
(:func:`document`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import omnictrl

ROOT = Path(__file__).resolve().parents[1]

#: (scenario, preset, display name) of each robot, in table order.
ROBOTS: tuple[tuple[str, str, str], ...] = (
    ("paper", "kiwi", "kiwi (`paper`)"),
    ("omni4", "omni4", "omni4"),
    ("mecanum4", "mecanum4", "mecanum4"),
)
#: Wheel torque limits of the main table, N·m (None: the scenario's ±300).
LIMITS: tuple[float | None, ...] = (None, 1.0, 0.3)
#: Limits of the sweep of the paper's controller, N·m.
SWEEP: tuple[float, ...] = (0.15, 0.1, 0.08)
#: The allocations of the paper's law.
ALLOCATIONS: tuple[str, ...] = ("clip", "optimal")
#: The baselines (they use the scenario's allocation).
BASELINES: tuple[str, ...] = ("computed-torque", "sliding-mode", "cascade-pi")
#: The wheel that fails: wheel 1 (1-based), dead, from 20 s.
FAULT_WHEEL, FAULT_START = 1, 20.0
#: Start of the window of the peak error, s (the initial error of 0.4 m decays first).
PEAK_FROM = 5.0
#: Seed of the identification's excitation (the runs themselves draw nothing).
SEED = 0
#: MuJoCo identifications: (label, preset, ModelOptions changes).
IDENTIFICATIONS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("kiwi", "kiwi", {}),
    ("omni4", "omni4", {}),
    ("mecanum4", "mecanum4", {}),
    (
        "mecanum4, 16 rollers, stiff",
        "mecanum4",
        {"n_rollers": 16, "solref": (0.001, 1.0), "timestep": 2.5e-4},
    ),
)
#: Target of the largest relative error of an entry of the identified B.
B_TARGET = 0.01
#: Largest size of a written figure, bytes (the PNGs are committed).
MAX_PNG_BYTES = 100_000
AXES = ("x", "y", "theta")


def g(value: Any, digits: int = 3) -> str:
    """A number in ``digits`` significant figures."""
    return f"{float(value):.{digits}g}"


def triple(values: Sequence[float], digits: int = 3) -> str:
    """``a / b / c``."""
    return " / ".join(g(v, digits) for v in values)


def limit_name(limit: float | None) -> str:
    """How a limit is shown."""
    return "±300 (scenario)" if limit is None else f"±{limit:g}"


@dataclass(frozen=True)
class Row:
    """What the tables show of one run."""

    status: str
    note: str
    rms: float
    rms_axes: list[float]
    peak: list[float]
    sat: float
    unmet: list[float]
    first_violation: float | None
    t: np.ndarray = field(repr=False)
    error: np.ndarray = field(repr=False)


@dataclass
class Study:
    """Every run of the page."""

    models: dict[str, dict[str, Any]] = field(default_factory=dict)
    closed_form: dict[str, float] = field(default_factory=dict)
    main: dict[tuple[str, str], dict[str, Row]] = field(default_factory=dict)
    sweep: dict[tuple[str, float], dict[str, Row]] = field(default_factory=dict)
    fault: dict[tuple[str, str, bool], Row] = field(default_factory=dict)
    sound: dict[str, Row] = field(default_factory=dict)
    ident: dict[str, Any] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)


def table(head: Sequence[str], body: Sequence[Sequence[str]], right: int = 1) -> str:
    """A Markdown table, columns from ``right`` on right-aligned."""
    align = ["---"] * right + ["---:"] * (len(head) - right)
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(align) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in body]
    return "\n".join(lines)


def section_presets(study: Study) -> str:
    body = []
    for _, preset, _ in ROBOTS:
        for i, w in enumerate(study.models[preset]["wheels"]):
            px, py = w["position"]
            dx, dy = w["direction"]
            name = f"{i + 1}" + (
                f" ({('FL', 'FR', 'RL', 'RR')[i]})" if preset == "mecanum4" else ""
            )
            body.append(
                [
                    preset if i == 0 else "",
                    name,
                    f"({px:.4f}, {py:.4f})",
                    f"({dx:.4f}, {dy:.4f})",
                    f"{math.degrees(math.atan2(dy, dx)) % 360:.0f}°",
                    f"{w['radius']:g}",
                    f"{math.degrees(w['roller_angle']):+.0f}°",
                ]
            )
    head = ["preset", "wheel", "p_i (m)", "d_i", "angle of d_i", "r_i (m)", "γ_i"]
    return f"""## The presets

![The three presets seen from above](img/robots_presets.png)

A robot is 3 to 8 wheels in the body frame (x forward, y left, z up, yaw θ and ω positive
counter-clockwise seen from above). Wheel i sits at p_i (from the centre of mass), drives along the
unit vector d_i and has radius r_i; **a positive wheel speed moves the chassis along +d_i**, and a
positive torque pushes it along +e_i
(below; d_i for an omni wheel). Its rollers' axles make the angle γ_i with d_i, **measured from
d_i towards a_i = z × d_i** (d_i turned by +90°, the wheel's axle): 0 for an omni wheel, ±45° for a
mecanum wheel. The figure marks the axle of the roller in contact with the floor (orange); seen
from above through the wheel, the top rollers show its mirror image, which is the X of the usual
mecanum layout. **Wheels are numbered in the order their torques are listed** (`tau_1`, `tau_2`, …
in the log, `controller.tau_min` and `tau_max`, `faults.wheel`), from 1 here and in scenario files,
from 0 in the core.

- `kiwi`, the paper's robot: three omni wheels at L = 0.4 m, at 30°, 150° and 270°, driving along
  d = (−1/2, √3/2), (−1/2, −√3/2), (1, 0) exactly, so that p_i = L (d_iy, −d_ix) and r ω_i = d_i ·
  v + L ω: a positive speed on every wheel turns the robot counter-clockwise.
- `omni4`: four omni wheels at L, at 45°, 135°, 225° and 315°, each driving counter-clockwise (d_i
  = (−sin φ_i, cos φ_i)).
- `mecanum4`: four mecanum wheels at the corners of a square, lx = ly = L/√2, in the order FL, FR,
  RL, RR (front left, front right, rear left, rear right), all driving forward (d_i = +x), rollers
  at −45°, +45°, +45°, −45°, so that r ω_i = vx ∓ vy ∓ (lx + ly) ω with the signs (−, −) for FL,
  (+, +) for FR, (+, −) for RL and (−, +) for RR.
- `custom`: `[robot]` lists each wheel's `position_x`, `position_y`, `drive_angle_deg`, `radius`,
  `roller_angle_deg`; the core refuses fewer than 3 or more than 8 wheels, two wheels in one place,
  roller angles beyond ±80° and layouts whose J has rank below 3 (docs/scenarios.md).

{table(head, body, right=2)}
"""


def matrix_rows(preset: str, name: str, m: np.ndarray) -> list[list[str]]:
    return [
        [
            preset if i == 0 else "",
            f"{name} {AXES[i]}".replace("theta", "θ"),
            *(f"{v:.5f}" for v in m[i]),
        ]
        + [""] * (4 - m.shape[1])
        for i in range(3)
    ]


def section_model(study: Study) -> str:
    c = study.closed_form
    body = []
    for _, preset, _ in ROBOTS:
        body += matrix_rows(preset, "B", np.asarray(study.models[preset]["B"]))
    diag = []
    for _, preset, _ in ROBOTS:
        mod = study.models[preset]
        b = np.asarray(mod["B"])
        diag.append(
            [
                preset,
                triple(np.diag(mod["A"]), 4),
                triple(np.diag(mod["K"]), 4),
                triple(np.abs(b).sum(axis=1), 4),
            ]
        )
    p = omnictrl.load_scenario("paper").to_config()["plant"]
    iw_r2 = p["Iw"] / p["r"] ** 2
    mxx = []
    for _, preset, _ in ROBOTS:
        j = np.asarray(study.models[preset]["J"])
        mxx.append(p["m"] + p["Iw"] * float(j[:, 0] @ j[:, 0]))
    return f"""## The model of any layout

Rolling without slip along the axle u_i = cos γ_i d_i + sin γ_i a_i of the roller in contact (the
roller turns freely about it, so along u_i the contact point moves with the wheel's rim) gives each
wheel's speed from the body velocity V = (vx, vy, ω):

```text
r_i ω_i = e_i · (vx − ω p_iy, vy + ω p_ix),      e_i = d_i + tan(γ_i) a_i
ω = J V,   J_i = (e_ix, e_iy, p_ix e_iy − p_iy e_ix) / r_i
```

With the chassis' mass m and yaw inertia Iv (of the whole robot), each wheel's axle inertia Iw,
viscous friction c and gear n (the same on every wheel; the rollers' own inertia neglected), the
kinetic energy is ½ Vᵀ diag(m, m, Iv) V + ½ Iw |J V|², the wheel torques do the work τ · ω = (Jᵀ τ)
· V, and Lagrange's equations in the rotating body frame give

```text
M V' = n Jᵀ τ − c Jᵀ J V + m ω (vy, −vx, 0),        M = diag(m, m, Iv) + Iw Jᵀ J
V'   = A V + K (ω vy, −ω vx, 0) + B τ + d
B = n M⁻¹ Jᵀ  (3 × N),   A = −c M⁻¹ Jᵀ J,   K = m M⁻¹  (its first two columns act on ω (vy, −vx))
```

**The kiwi is the paper's model (5).** With d_i = (−1/2, ±√3/2), (1, 0) and p_i = L (d_iy, −d_ix),
J = [d_i, L] / r and Jᵀ J = diag(3/2, 3/2, 3 L²) / r², so M is diagonal and

```text
B = [[−b1, −b1, 2 b1], [√3 b1, −√3 b1, 0], [b2, b2, b2]],   b1 = n r / D1,   b2 = n r L / D2
a1 = A_xx = A_yy = −3 c / D1,   a2 = K_xx = K_yy = 2 m r² / D1,   a3 = A_θθ = −3 c L² / D2
D1 = 3 Iw + 2 m r²,   D2 = 3 Iw L² + Iv r²
```

(the second row with the corrected sign, docs/errata.md). The plant and the controller keep this
closed form for the kiwi, so that the paper's robot gives the same trajectory bit for bit as before
other robots existed (`kiwi_preset_is_the_papers_model_bit_for_bit` in
`crates/omnictrl-core/src/robot/tests.rs`; the general derivation agrees with it to rounding). For
the paper's parameters (m = 9 kg, L = 0.4 m, r = 0.05 m, Iv = 11 kg m², Iw = 0.05 kg m², c = 0.02,
n = 1): b1 = {g(c["b1"], 5)}, b2 = {g(c["b2"], 5)}, a1 = {g(c["a1"], 5)}, a2 = {g(c["a2"], 5)}, a3
= {g(c["a3"], 5)}.

For four wheels B is 3 × 4: the torque law (25) asks for a body-frame acceleration and the
allocation (next section) turns it into four torques; its right inverse is Bᵀ(BBᵀ)⁻¹. omni4 and
mecanum4 also have diagonal M (their Jᵀ J are diag(2, 2, 4 L²)/r² and diag(4, 4, 4 (lx + ly)²)/r²,
`crates/omnictrl-core/src/robot/tests.rs` checks both by hand).

The derived matrices for the paper's parameters (`omnictrl._core.robot_model`, the numbers the core
uses):

{table(["preset", "row", "wheel 1", "wheel 2", "wheel 3", "wheel 4"], body, right=2)}


{table(["preset", "diag A (1/s)", "diag K", "Σ_i abs(B_ki) per axis (x / y / θ)"], diag)}

The wheels' inertia weighs more than the chassis: M_xx = m + Iw Σ_i e_ix² / r_i², and Iw / r² =
{g(iw_r2, 3)} kg here, so the robot moves along x like {triple(mxx, 3)} kg (kiwi / omni4 /
mecanum4; each 45° mecanum wheel has |e_i|² = 2). The last column bounds the acceleration one axis
gets from ±1 N·m on every wheel: mecanum4 has the least translational authority of the three for
the same torque limit, omni4 the most.
"""


def section_allocation(study: Study) -> str:
    tight = study.main["kiwi", limit_name(1.0)]
    four = study.main["omni4", limit_name(0.3)]
    return f"""## The allocation

The torque law (25) gives a body-frame acceleration u (m/s², m/s², rad/s²); `controller.allocation`
says how the wheels share it (`crates/omnictrl-core/src/allocation.rs`):

- `clip`, the paper's: τ = sat(P u), P the right inverse of B (B⁻¹ for three wheels, the
  minimum-norm Bᵀ(BBᵀ)⁻¹ for more), each wheel then clipped to its limits. For the kiwi this is the
  paper's sat(B⁻¹ u) bit for bit. A wheel that clips keeps the others at their share, so B τ turns
  away from u.
- `optimal`: the torques within the box that come closest to the demand,

  ```text
  min |B τ − u|² + ρ |τ|²   subject to   τ_min ≤ τ ≤ τ_max
  ```

  by a primal active-set method started from sat(P u) (a Cholesky solve over the free wheels per
  iteration, on the stack, at most 4 × 8 iterations, every step feasible and never worse than the
  start). ρ = 1e-9 times the mean squared column norm of B: with more than three wheels Bᵀ B has
  rank 3 and torques differing by a vector of B's null space (wheels pushing against each other)
  give the same B τ; ρ picks the least-norm one and keeps the problem well posed when B loses rank
  (a dead wheel on three wheels). A wheel at its limit leaves the others to make up what it cannot
  give, so a demand the box can deliver is delivered.

What the wheels could not deliver, **u − B τ**, is in every step's report (`unmet`) and in the log
(`unmet_x`, `unmet_y`, `unmet_theta`); the tables below give its peak. It is zero to rounding when
nothing saturates (peak {g(study.main["omni4", limit_name(None)]["blf-dsc, optimal"].unmet[1], 2)}
m/s² on omni4 with ±300 N·m), and it is the honest measure of saturation on a robot whose wheels
can help each other: a clipped wheel with `optimal` may leave no unmet demand at all.

**What this does to the paper's proof.** The auxiliary system (10) is driven by B Δτ with Δτ =
τ_cmd − sat(τ_cmd) (7), τ_cmd = P u. For a full-rank B, B P = I, so

```text
B Δτ = B P u − B sat(τ) = u − B τ       (the unmet demand)
```

The proof's assumption on the saturation error (a bounded Δτ) is therefore an assumption on the
body-frame shortfall u − B τ, the only thing the error dynamics see: the wheel-space Δτ can be
large while the robot gets what it asked for. With `optimal` the torques move within B's null space
and along the box to meet u, so whenever the box can deliver u the auxiliary system sees no
shortfall at all and β stays where it is; only a demand beyond the box drives (10), by what is
truly missing. With a known wheel fault (`faults.wheel_known = true`) the controller allocates over
B diag(λ), what the robot receives per unit of wheel torque, and the shortfall is measured against
that weakened B; not told, it measures against the sound B and sees no shortfall from the dead
wheel (the loss then acts as a disturbance the adaptive terms must absorb). On three wheels a dead
wheel leaves B diag(λ) of rank 2, P is the regularised right inverse and B P ≠ I: the auxiliary
system then sees the part of u no torque can give.

In the runs below the two allocations differ little because the paper's law rarely saturates: with
±1 N·m on the kiwi the wheels saturate {g(100 * tight["blf-dsc, clip"].sat, 2)}
% of the time with `clip` and {g(100 * tight["blf-dsc, optimal"].sat, 2)} % with `optimal`, and the
peak unmet demand is {triple(tight["blf-dsc, clip"].unmet)} against
{triple(tight["blf-dsc, optimal"].unmet)}; on omni4 with ±0.3 N·m the peak yaw error after 5 s is
{g(four["blf-dsc, clip"].peak[2])} rad with `clip` and {g(four["blf-dsc, optimal"].peak[2])} rad
with `optimal`.
"""


def section_mujoco(study: Study) -> str:
    if not study.ident:
        return "## The MuJoCo robots\n\n(Not run: `--no-mujoco`.)\n"
    body = []
    for label, _, _ in IDENTIFICATIONS:
        r = study.ident[label]
        o = r.options
        err = np.abs(np.asarray(r.relative_error("B")))
        i, j = np.unravel_index(int(np.argmax(err)), err.shape)
        body.append(
            [
                label,
                f"{o.n_rollers} {o.roller_shape}",
                f"{o.solref[0] * 1e3:g} ms",
                f"{o.timestep * 1e3:g} ms",
                f"{100 * r.max_B_error():.2f} %",
                f"B[{AXES[i]}, {j + 1}]".replace("theta", "θ"),
                f"{100 * float(np.max(err[1])):.2f} %",
                "yes" if r.max_B_error() < B_TARGET else "**no**",
                triple(r.fitted["r2"], 3),
                f"{r.wall_time:.1f}",
            ]
        )
    head = [
        "model",
        "rollers",
        "solref",
        "step",
        "max B error",
        "worst entry",
        "y row",
        "< 1 %",
        "fit R² (x / y / θ)",
        "MuJoCo s",
    ]
    mec = study.ident["mecanum4"]
    mec16 = study.ident[IDENTIFICATIONS[-1][0]]
    return f"""## The MuJoCo robots

`omnictrl.mujoco` builds the roller-level model of any layout (`python/omnictrl/mujoco/layout.py`,
`model.py`): a chassis on a free joint, the wheels at p_i with their frame's x axis along d_i and
axle along z × d_i, per wheel a ring of passive rollers on hinges shaped so that the axle stays r
above the floor; a mecanum wheel's rollers are the omni wheel's turned by γ_i about their radial
line, so that omni4's rollers lie in the wheel plane and mecanum4's are at 45°, each ellipsoid
longer along its tilted axle. Four wheels on a rigid chassis are statically indeterminate (the
rolling radius' ripple, tens of micrometres, is of the order of the contacts' compression, and the
wheels would hop in and out of contact), so from four wheels on each wheel body slides on a
vertical spring preloaded to its share of the weight, 2 mm static deflection by default
(`suspension_deflection`); the kiwi stays rigid. Masses, inertias, friction and gear are the
scenario's, as for the kiwi in [mujoco.md](mujoco.md).

`omnictrl.mujoco.identify("paper", wheels=...)` drives each robot open loop with seeded multisine
torques (0.4 N·m, 30 s, seed {SEED}) and fits V' = A V + C (ω vy, −ω vx) + B τ by least squares;
the table compares the fitted B with the derived one, each entry's error relative to the largest
entry of its row. Target: every entry within {100 * B_TARGET:g} %.

![Error of every entry of the identified B](img/robots_identification.png)

{table(head, body)}

The omni robots meet the target. The mecanum with the default 8 rollers misses it on its lateral
row ({100 * float(np.max(np.abs(np.asarray(mec.relative_error("B"))[1]))):.1f} %): a roller whose
centre is ψ past the bottom has its axle tilted out of the floor's plane, so the wheel rolls with
tan(γ) / cos(ψ) in place of tan(γ), on average 1.027 times it over the pitch of 8 rollers, and that
takes about 2 % off the y row, where tan(γ) is all the wheel contributes; the ripple of that angle
at the roller-passing frequency, through wheels of Iw / r² = 20 kg each, is most of the residual
(fit R² {triple(mec.fitted["r2"], 2)}, against above 0.999 for omni4). More rollers shrink the
bias, but then two rollers share the contact and fight; 16 rollers with a stiffer contact (solref 1
ms, step 0.25 ms) meet the target ({100 * mec16.max_B_error():.2f} %) at
{g(mec16.wall_time / mec.wall_time, 2)} times the cost
({mec16.wall_time:.0f} s against {mec.wall_time:.0f} s of MuJoCo for 30 s).
"""


def status_cell(row: Row) -> str:
    if row.status == "held":
        return "held"
    when = f" at {row.first_violation:.4g} s" if row.first_violation is not None else ""
    return f"**{row.status}**{when}"


def results_table(study: Study, preset: str) -> str:
    body = []
    for limit in LIMITS:
        rs = study.main[preset, limit_name(limit)]
        for k, (name, row) in enumerate(rs.items()):
            body.append(
                [
                    limit_name(limit) if k == 0 else "",
                    name,
                    status_cell(row),
                    g(row.rms, 4),
                    triple(row.peak),
                    f"{100 * row.sat:.2f}",
                    triple(row.unmet),
                ]
            )
    head = [
        "limits (N·m)",
        "controller",
        "status",
        "RMS last 10 s",
        f"peak abs(q − q_r) after {PEAK_FROM:g} s (x / y / θ)",
        "saturated (%)",
        "peak abs(u − Bτ) (x / y / θ)",
    ]
    return table(head, body, right=3)


def section_results(study: Study) -> str:
    parts = [
        f"""## Every robot, every controller

The paper's scenario (60 s, 1 ms period, figure-eight reference, initial error 0.4 m / 0.4 m / 0.3
rad, bounds b1 = b2 = 0.5) on each robot: `paper` (kiwi), `omni4` and `mecanum4` (the same scenario
on four wheels), with the scenario's ±300 N·m (nothing saturates), with ±1 N·m and with ±0.3 N·m
per wheel; the paper's law with each allocation, and the three baselines of
[ablation.md](ablation.md) with the scenario's allocation (`clip` on the kiwi, `optimal` on four
wheels; a baseline also shares its demand through the allocation, except `cascade-pi`, whose
per-wheel PI loops give torques directly, so its unmet demand is that of its own wheel commands).
Status: `held`; `violated` (the controller left its own constraint set); `bounds exceeded` (the
true error crossed a bound, the controller's own error did not). RMS of the true error q − q_r over
the last 10 s, root of the sum over the axes (m and rad mixed); the peak true error after the first
{PEAK_FROM:g} s (m, m, rad); the share of steps with a wheel at its limit; the peak unmet demand
(m/s², m/s², rad/s²).
"""
    ]
    for _, preset, title in ROBOTS:
        parts.append(f"### {title}\n\n{results_table(study, preset)}\n")
    held = [r for rs in study.main.values() for r in rs.values() if r.status == "held"]
    total = sum(len(rs) for rs in study.main.values())
    body = []
    for _, preset, _ in ROBOTS:
        for limit in SWEEP:
            rs = study.sweep[preset, limit]
            body.append(
                [preset, f"±{limit:g}"]
                + [
                    status_cell(rs[f"blf-dsc, {a}"]) + f" ({g(rs[f'blf-dsc, {a}'].rms, 3)})"
                    for a in ALLOCATIONS
                ]
            )
    sweep = table(
        [
            "robot",
            "limits (N·m)",
            "clip: status (RMS last 10 s)",
            "optimal: status (RMS last 10 s)",
        ],
        body,
        right=2,
    )
    best = {
        p: min(r.rms for n, r in study.main[p, limit_name(None)].items() if n in BASELINES)
        for _, p, _ in ROBOTS
    }
    paper = {p: study.main[p, limit_name(None)]["blf-dsc, optimal"].rms for _, p, _ in ROBOTS}
    laws = [r for rs in study.main.values() for n, r in rs.items() if n.startswith("blf")]
    most_sat = max(r.sat for r in laws)
    parts.append(
        f"""
**Findings.** {len(held)} of the {total} runs above hold their bounds. The paper's controller
tracks the four-wheeled robots as it tracks the kiwi: RMS of the last 10 s
{triple([paper[p] for _, p, _ in ROBOTS], 3)} (kiwi / omni4 / mecanum4), against
{triple([best[p] for _, p, _ in ROBOTS], 3)} for the best baseline (as on the kiwi in
[ablation.md](ablation.md), the baselines track more closely than the paper's gains allow, and none
enforces the bounds). With ±1
and ±0.3 N·m the paper's law has a wheel at its limit at most {g(100 * most_sat, 2)} % of the time,
and the two allocations differ by up to about 10 % in the peak errors, neither consistently ahead.

Lowering the limit further finds the robots' torque authority (the Σ abs(B_ki) column above): the
paper's controller on the kiwi fails at ±0.08 N·m, on mecanum4 already at ±0.1 N·m, and omni4 holds
at ±0.08 N·m, with either allocation (the RMS of the last 10 s in brackets):

{sweep}
"""
    )
    return "\n".join(parts)


def section_fault(study: Study) -> str:
    body = []
    for _, preset, _ in ROBOTS:
        for allocation in ALLOCATIONS:
            for known in (False, True):
                row = study.fault[preset, allocation, known]
                body.append(
                    [
                        preset,
                        allocation,
                        "yes" if known else "no",
                        status_cell(row),
                        triple(row.peak),
                        f"{100 * row.sat:.1f}",
                        triple(row.unmet),
                    ]
                )
        body.append(
            [
                preset,
                "(sound)",
                "",
                status_cell(study.sound[preset]),
                triple(study.sound[preset].peak),
                "",
                "",
            ]
        )
    head = [
        "robot",
        "allocation",
        "told",
        "status",
        f"peak abs(q − q_r) after {FAULT_START:g} s (x / y / θ)",
        "saturated (%)",
        "peak abs(u − Bτ) until left (x / y / θ)",
    ]
    o_u, o_k = study.fault["omni4", "optimal", False], study.fault["omni4", "optimal", True]
    m_u, m_k = study.fault["mecanum4", "optimal", False], study.fault["mecanum4", "optimal", True]
    k_u, k_k = study.fault["kiwi", "optimal", False], study.fault["kiwi", "optimal", True]
    four_hold = all(
        study.fault[p, a, k].status == "held"
        for p in ("omni4", "mecanum4")
        for a in ALLOCATIONS
        for k in (False, True)
    )
    kiwi_fail = all(
        study.fault["kiwi", a, k].status != "held" for a in ALLOCATIONS for k in (False, True)
    )
    return f"""## A wheel that fails

`[faults]` makes one wheel deliver only the fraction λ (`wheel_effectiveness`) of its torque from
`wheel_start` on (`Plant::delivered`); with `wheel_known = true` the controller's allocation
switches at that time to B diag(λ) (`Controller::allocation_at`), otherwise it goes on as if every
wheel were sound. The built-in `omni4-wheel-fault` kills wheel 1 at 20 s, not told; here the same
fault runs on every robot, told and not, with both allocations (the paper's scenario otherwise,
±300 N·m). Peak true error from the fault on, peak unmet demand until the constraint set is left
(the whole run when it is not); the row `(sound)` is the same run without the fault.

{table(head, body, right=3)}

![Pose error of the three robots with wheel 1 dead from 20 s](img/robots_fault_errors.png)

**Four wheels survive a dead wheel; three do not.**
{"Every" if four_hold else "Not every"} four-wheeled run holds its bounds:
three wheels of omni4 or mecanum4 still span the body's three directions, and B diag(λ) keeps rank
3. Not told, the robot loses tracking for a while and the peak error from 20 s is
{triple(o_u.peak)} (omni4) and {triple(m_u.peak)} (mecanum4), against
{triple(study.sound["omni4"].peak)} and {triple(study.sound["mecanum4"].peak)} without the fault;
told, the allocation gives the dead wheel's share to the other three and the error is that of the
sound robot ({triple(o_k.peak)} and {triple(m_k.peak)}). The unmet demand stays zero in both: not
told, the controller believes the dead wheel delivers; told, the other three deliver everything.
The two allocations give the same runs here, since nothing saturates.

On the kiwi {"every run leaves its constraint set" if kiwi_fail else "not every run fails"}, told
or not, at {g(k_u.first_violation, 4)} s not told and {g(k_k.first_violation, 4)} s told (optimal
allocation), and the robot is then lost (peak errors of {triple(k_u.peak)} and {triple(k_k.peak)},
torques at the ±300 N·m limit): two omni wheels give forces in only two independent body
directions, so the robot cannot follow a reference that needs all three, however the torque is
shared. Told of the fault, the allocation reports the shortfall before the set is left (peak unmet
demand {triple(k_k.unmet)}, against {triple(k_u.unmet)} not told), and the auxiliary system is
driven by it, but a bounded auxiliary state
cannot give back a direction the wheels no longer have. The core's own test (20 s, the wheel dead
from 5 s) sees the kiwi's error grow about ten-fold and stay inside the bounds over that horizon;
over 60 s it does not.
"""


def unwrap(text: str) -> str:
    """Join the soft-wrapped lines of each paragraph and list item (code and tables kept)."""
    out: list[str] = []
    fence = False
    for line in text.split("\n"):
        st = line.strip()
        if st.startswith("```"):
            fence = not fence
        prose = bool(st) and not fence and not st.startswith(("```", "|", "#", "!", "<!--", "- "))
        prev = out[-1].strip() if out else ""
        joinable = prev and not prev.startswith(("```", "|", "#", "!", "<!--")) and not fence
        if prose and joinable and not (out[-1].startswith("  ") and not line.startswith("  ")):
            out[-1] += " " + st
        else:
            out.append(line)
    return "\n".join(out)


def document(study: Study, figures: Sequence[Path], wall: float) -> str:
    secs = ", ".join(f"{k} {v:.0f} s" for k, v in study.seconds.items())
    return f"""# Robots: wheels, model, allocation, a wheel that fails

<!-- Generated by benchmarks/robots.py; edit that script, not this file. -->

omnictrl controls robots of 3 to 8 wheels: the paper's three-wheeled kiwi, the presets `omni4` and
`mecanum4`, or any wheels listed one by one in a scenario's `[robot]` section. This page shows the
presets and their sign conventions, derives the body-frame model of any layout and how it reduces
to the paper's, describes the two allocations and what they do to the paper's proof, checks the
model against the MuJoCo robots, and runs the paper's controller and the baselines on every robot,
with tight torque limits and with a wheel that dies. Regenerate the page and its figures with

```sh
python benchmarks/robots.py
```

(about {wall:.0f} s: {secs}). Try a robot yourself with `omnictrl run omni4`, `omnictrl run
mecanum4 --set controller.allocation=clip` or `omnictrl run omni4-wheel-fault --set
faults.wheel_known=true`.

{section_presets(study)}
{section_model(study)}
{section_allocation(study)}
{section_mujoco(study)}
{section_results(study)}
{section_fault(study)}"""
