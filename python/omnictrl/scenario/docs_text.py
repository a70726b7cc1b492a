# ruff: noqa: E501 - the text of the Markdown file, lines as long as its tables
"""The hand-written text of ``docs/scenarios.md``, around the tables :mod:`.docs` generates."""

from __future__ import annotations

INTRO = r"""# Scenarios

A scenario describes one simulation run: the robot, the controller, the
reference trajectory, the disturbance, the measurement noise, the initial
state and the simulation settings. Scenarios are TOML files. Every section
and every key is optional: whatever a file leaves out takes the value of
the paper's simulation, so the smallest valid scenario is an empty file, and

```toml
[controller]
tau_min = [-1.0, -1.0, -1.0]
tau_max = [1.0, 1.0, 1.0]
```

is the paper's scenario with tight torque limits.

```console
$ omnictrl scenarios                       # the built-in scenarios
$ omnictrl show paper > my.toml            # a complete, commented copy to edit
$ omnictrl validate my.toml                # "ok", or the error
$ omnictrl run my.toml --out results/my    # simulate and write the results
```

From Python:

```python
import omnictrl

scenario = omnictrl.load_scenario("my.toml", overrides=["plant.m=9.5"])
result = omnictrl.simulate(scenario)
print(scenario.to_toml())          # the resolved scenario
```

## Conventions

* SI units throughout: m, rad, s, kg, N·m.
* A vector is a list of three numbers. Vectors over the axes are ordered
  (x, y, theta); the torque limits are per wheel (1, 2, 3).
* Integers are accepted wherever a number is expected (`m = 9` is `9.0`);
  a number is not accepted where an integer is expected (`substeps = 2.0` is
  an error). Booleans are never numbers.
* `nan` and `inf` are refused everywhere: every number must be finite.
* Equation numbers below, such as (18), are those of the paper the
  controller comes from (see `docs/equations.md`).

## File layout

```toml
name = "paper"                      # optional; default: the file name without .toml
description = "One line shown by `omnictrl scenarios`."

[plant]        # the simulated robot
[model]        # the controller's nominal model (optional)
[controller]   # gains, bounds, options
[reference]    # the reference trajectory q_r(t)
[disturbance]  # the disturbance d(t), with optional band-limited noise
[noise]        # measurement noise on what the controller reads
[initial]      # the initial state, including the RBF weights
[sim]          # duration, step, integration and seed
```

### Top level
"""

PLANT = r"""
### `[plant]`: the simulated robot
"""

MODEL_AND_CONTROLLER = r"""
The model coefficients a1, a2, a3, b1, b2 and the input matrix B follow
from these (see `docs/equations.md`); B must be invertible, which the core
checks.

### `[robot]`: the robot's wheels

The paper's robot (`kiwi`: three omni wheels at 30°, 150° and 270°) unless
said otherwise. `omni4` (four omni wheels at 45°, 135°, 225°, 315°) and
`mecanum4` (four mecanum wheels at the corners of a square, rollers at ∓45°)
are sized by `plant.L` (the distance from the centre of mass to every wheel)
and `plant.r` (their radius). `preset = "custom"` takes the wheels one value
per wheel from the arrays below (3 to 8 wheels, all arrays of one length);
`plant.L` and `plant.r` are then unused. The core derives the body-frame
model (B, the damping, the wheels' share of the inertia) from the wheels,
and refuses a layout that cannot drive x, y and yaw (a B of rank < 3) or two
wheels at one place. `docs/robots.md` has the sign conventions, the
derivation and the figures. The `[controller]` keys with one value per
wheel (`tau_min`, `tau_max`, `dtau_max`, `cascade_kp`, `cascade_ki`) take
the robot's number of values; left out (or at their default), they follow
its wheels.
"""

ROBOT_AFTER_AND_MODEL = r"""
### `[model]`: the controller's nominal model

The same keys as `[plant]`, with the same ranges. The controller uses these
values for B (in the torque law and the auxiliary system) while the plant
uses `[plant]`; a difference between the two simulates a model mismatch.

* No `[model]` section: the model equals the plant.
* A `[model]` section with some keys: the keys given replace the plant's,
  the others are the plant's. `[model]` with `m = 10.0` alone is "the
  controller believes the robot weighs 10 kg".

### `[controller]`

One table; its keys are listed here by the control law that reads them
(`law` selects the law; a key of another law is accepted and unused).
"""

CONTROLLER_NOTES_AND_REFERENCE = r"""
Notes:

* **RBF centres.** `"uniform"` places node j at
  `lo + (hi - lo) (j - 1) / (N - 1)` on every axis, with `[lo, hi] =
  rbf_centre_range` and N = `rbf_nodes` (the paper's choice: 11 nodes on
  [-1, 1]; a single node sits at the middle of the range). Otherwise give exactly `rbf_nodes` centres, each a list
  `[vx, vy, w]` of finite numbers; `rbf_centre_range` is then unused.

  ```toml
  rbf_nodes = 3
  rbf_centres = [[-0.5, -0.5, -0.5], [0.0, 0.0, 0.0], [0.5, 0.5, 0.5]]
  ```

* **Cross term.** `"nonsingular"` is the exact, division-free form of the
  term that cancels the cross term of the Lyapunov derivative. `"paper"` is
  the paper's literal `(lambda1 / lambda2) (S e2)`, which divides by
  lambda2 and is kept to reproduce its failure; `cross_eps` regularises the
  division.
* **Compensation.** `"eq7"`: `dtau = tau - sat(tau)` (the default, stable);
  `"eq21"`: `dtau = sat(tau) - tau` (the convention the paper's eq. 21
  needs; it winds up under tight limits); `"off"`: no saturation
  compensation (beta stays zero when it starts at zero); `"limited"`:
  eq. (7) with the saturation error clipped to `|dtau_i| <= dtau_max_i` and
  beta2 projected onto `|beta2_i| <= beta2_max_i`, so the auxiliary system
  stays bounded under persistent saturation (see [ablation.md](ablation.md)).
* **Law and ablations.** `law` selects the paper's controller
  (`"blf-dsc"`) or a baseline; a baseline uses the nominal model, the
  torque limits, its own gains (`ct_*`, `smc_*`, `cascade_*`) and `b1`, `b2`
  only to report its margins, which it does not enforce. `surface`,
  `tau_f`, `lyapunov`, `rbf`, `cross_term` and `compensation` each replace
  or remove one block of the paper's controller; `omnictrl compare` runs
  them side by side.
* **Barrier clip.** The barrier functions are defined only inside the
  constraint set |e_i| < b_i and grow without limit at its edge. The
  controller evaluates them at the error clipped to
  `|e_i| <= (1 - barrier_clip) b_i`, so the torque stays finite near and
  beyond the bound; a row where a bound is crossed is flagged
  (`constraint_ok = 0` in the trajectory).

### `[reference]`: the reference trajectory

`type` selects the kind of reference; the other keys depend on it, and a
key of another type is an error that names the type it belongs to. Every
type has an analytic derivative q_r'(t), which the controller uses in (18).
The default type is `"sinusoid"`, element-wise over (x, y, theta):

    q_r(t)  = offset + amplitude * sin(omega * t + phase) + rate * t
    q_r'(t) = amplitude * omega * cos(omega * t + phase) + rate
"""

CIRCLE = r"""
The default is the paper's `q_r(t) = (1.5 sin 0.1t, sin 0.2t, sin 0.1t)`.

The other types are converted to one of the two forms the native core
evaluates: circles and figure eights are sinusoids with rates, waypoints a
piecewise cubic. Python asks the core to evaluate them
(`omnictrl.references.evaluate`), for plots and the feasibility checks.

### Circle (`type = "circle"`)

With `phi = omega * t + phase` and `centre = [cx, cy]`:

    x_r = cx + radius * cos(phi)        x_r' = -radius * omega * sin(phi)
    y_r = cy + radius * sin(phi)        y_r' =  radius * omega * cos(phi)
    theta_r = phi + pi/2 + theta0       theta_r' = omega     (heading "tangent", omega >= 0)
    theta_r = phi - pi/2 + theta0       theta_r' = omega     (heading "tangent", omega < 0)
    theta_r = theta0                    theta_r' = 0         (heading "fixed")

The robot moves at the speed `radius * |omega|` and laps in
`2 pi / |omega|` s; `omega < 0` runs clockwise. With the tangent heading the
robot turns with the path and `theta_r` keeps growing (it is not wrapped to
(-pi, pi]), so the pose bound of the feasibility check grows with the run.
"""

LEMNISCATE = r"""
### Figure eight (`type = "lemniscate"`)

A lemniscate of Gerono, with `phi = omega * t + phase`:

    x_r = cx + a * sin(phi)                        x_r' = a * omega * cos(phi)
    y_r = cy + (a / 2) * sin(2 phi)                y_r' = a * omega * cos(2 phi)
    theta_r = theta0 + theta_amplitude * sin(phi)  theta_r' = theta_amplitude * omega * cos(phi)

The figure is `2 a` wide and `a` high, crosses itself at the centre and
takes `2 pi / |omega|` s; `theta_amplitude = 0` keeps the heading fixed.
"""

WAYPOINTS = r"""
### Waypoints (`type = "waypoints"`)

Timed poses joined by a clamped cubic spline
(`scipy.interpolate.CubicSpline(times, poses, bc_type="clamped")`, one
spline per axis). It passes through every pose at its time, has continuous
first and second derivatives at the interior waypoints, and starts and ends
at rest (`q_r' = 0` at the first and the last time). Before `times[0]` and
after `times[-1]` the pose holds at the first and the last waypoint with
`q_r' = 0`; there the second derivative jumps to zero. On segment j, with
`s = t - times[j]`, `q_r = c0 + c1 s + c2 s^2 + c3 s^3` and
`q_r' = c1 + 2 c2 s + 3 c3 s^2`; the coefficients are computed when the
scenario is loaded and passed to the core. Angles are interpolated as plain
numbers: give theta unwrapped (e.g. 3.0 then 3.3, not 3.0 then -2.98).
"""

WAYPOINTS_AFTER_AND_DISTURBANCE = r"""
```toml
[reference]
type = "waypoints"
poses = [[0.0, 0.0, 0.0], [1.0, 0.5, 0.3], [2.0, 0.0, 0.0]]
times = [0.0, 15.0, 30.0]
```

### `[disturbance]`: the disturbance d(t)

Added to the body acceleration V' of the plant (8), element-wise over
(x, y, theta), as a sum of sinusoids, a constant and noise:

    d(t) = sum_k amplitude_k * sin(omega_k * t + phase_k) + bias + n(t)

`amplitude`, `omega` and `phase` are each one row of three numbers (one
sinusoid per axis, the paper's form) or a list of rows, one per sinusoid
(at most 8, the same number of rows in all three keys; a zero amplitude
leaves an axis out of a row):

```toml
[disturbance]
amplitude = [[0.01, 0.01, 0.01], [0.05, 0.0, 0.0]]   # + a 7 rad/s term on x
omega     = [[1.0, 2.0, 3.0],    [7.0, 7.0, 7.0]]
phase     = [[0.0, 0.0, 0.0],    [0.0, 0.0, 0.0]]
```
"""

DISTURBANCE_NOTES_AND_NOISE = r"""
The default is the paper's `d(t) = 0.01 (sin t, sin 2t, sin 3t)` with no
noise. Set `amplitude = [0.0, 0.0, 0.0]` for no disturbance.

**Noise model.** n(t) is band-limited Gaussian noise, generated in Python
before the run and passed to the core as a sampled signal: white
standard-normal samples, one per controller period `sim.dt`, filtered by a
causal 4th-order Butterworth low-pass filter with its cut-off at
`noise_bandwidth` (`scipy.signal.butter` and `sosfilt`), then scaled so that
the stationary standard deviation of each axis is `noise_std`. The first
`ceil(10 / (noise_bandwidth * dt))` filtered samples (at most 10⁶) are
discarded, so the noise is stationary from t = 0. The core interpolates the
samples linearly in time, so the RK4 stages see a continuous signal. The
logged disturbance (`d_x`, `d_y`, `d_theta`) includes the noise. An axis with
`noise_std = 0` has no noise; with every `noise_std = 0` nothing is drawn.

### `[noise]`: measurement noise

At every controller period the controller reads `q + n_q` and `V + n_V`
instead of the true pose and velocity, with independent white Gaussian
`n_q`, `n_V` (one sample per period and axis):
"""

NOISE_AFTER_AND_INITIAL = r"""
The trajectory logs the true state (`x` … `omega`); the controller's terms
(`e1`, `e2`, `alpha`, the margins, the torque) are computed from what it
read. The noise can therefore carry a measured error across its bound, where
the controller clips it (see `barrier_clip`) and the row is flagged.

### `[initial]`: the initial state
"""

INITIAL_AFTER_AND_SIM = r"""
The initial errors must lie inside the barrier bounds, where the barrier
functions are defined: `|e1_i(0)| < b1_i` with `e1 = q - q_r(0) - beta1`
(reported as `initial.q`) and `|e2_i(0)| < b2_i` with
`e2 = V - alpha(0) - beta2` and alpha(0) from (18) (reported as `initial.V`).
The differentiator starts at `xi1(0) = alpha(0)`, `xi2(0) = 0`.

`W` is one row per axis (x, y, theta) of one weight per RBF node, the
paper's `W_i(0) = zeros(11, 1)` by default. Give the values inline
(`W = [[...], [...], [...]]`) or the name of a `.npy` file or a
comma-separated `.csv` file holding an array of shape (3, `rbf_nodes`),
relative to the scenario file's directory (to the current directory for a
built-in scenario or `--set`). The file must lie in that directory or below
it, links followed: a scenario received from someone else cannot make
omnictrl read a file elsewhere on the machine. A weights file of more than
1 MiB and a scenario file of more than 1 MiB (or not UTF-8) are refused
unread. The `scenario.toml` of a run writes the values inline, so it does
not depend on the file.

### `[sim]`: simulation settings
"""

FAULTS = r"""
### `[faults]`: what the robot meets that the model leaves out

Every fault is off by default. Each has a size and its own window,
`<fault>_start` and `<fault>_duration` in seconds (`inf`, the default: to
the end of the run). They act in the order a real loop meets them:

- **the sensors**: the wheel encoders (`encoder_cpr` counts per
  revolution; the controller's body velocity is then the change of the
  counts over one period, through the wheels' least-squares inverse), a
  bias (`bias_q`, `bias_V`), a spike on the measured position (`outlier_size`
  m in a random direction, in a fraction `outlier_rate` of the periods), a
  stuck sensor (`stuck`: its value at `stuck_start` held), a lost pose
  (`dropout_rate`: the fraction of periods whose pose does not arrive; the
  last one is held; 1 loses it for good) and a transport delay
  (`delay_periods`: pose and velocity arrive that many periods late, up to
  64);
- **the timing**: missed periods (`missed_rate`: the controller does not
  run, the last torque is held) and jitter (`jitter` s: each new torque
  reaches the wheels up to that late within its period, uniformly);
- **the robot**: a wheel that delivers only `wheel_effectiveness` of its
  torque from `wheel_start` (`wheel` numbered from 1, in the order of the
  torques; with `wheel_known = true` the controller's allocation is told
  and shares the demand over the weakened B), drives that deliver only
  `torque_limit_scale` of `controller.tau_min`/`tau_max` (the controller
  is not told), a payload (`payload_mass` added to `plant.m`,
  `payload_inertia` to `plant.Iv`) and a push (`pulse`, added to the
  disturbance d, 0.2 s by default);
- **the task**: a step of the reference pose (`reference_jump`; its
  derivatives do not jump).

`slip_friction` lowers the friction of the floor and acts on the MuJoCo
plant only (the rigid-body plant has none, and refuses it); MuJoCo takes
the failing wheel and the slip, and refuses the other faults. The random
faults (missed periods, jitter, dropouts, outliers) draw from `sim.seed`
through a counter-based generator keyed by the fault and the period: the
same seed gives the same events, on every machine.
`docs/failure-modes.md` has what each does to the paper's controller.
"""

SIM_AFTER_AND_REST = r"""
A run has `round(duration / dt)` controller periods (rounded half away from
zero) and records one row more: row k is the time `t_k = k dt`. The
controller is sampled: it reads the state at `t_k`, computes the torque and
holds it over `[t_k, t_k + dt)` while the plant is integrated by RK4 with
`substeps` steps. The limit of 0.1 s on `dt` is a sanity check (the paper's
setting is 1 ms); the limit on the number of periods guards memory (each
row holds 66 float64 columns for three wheels, 3 more per extra wheel).

`seed` is the only source of randomness. The noise signals are drawn from
`numpy.random.default_rng` generators fed by
`numpy.random.SeedSequence(seed).spawn(3)`: one independent stream each for
the disturbance noise, the noise on q and the noise on V. The same seed
gives the same signals, bit for bit; changing one of the three leaves the
others as they were; and a shorter run sees the beginning of the signals
of a longer one. A scenario without noise or random faults does not use the seed.

## Validation

A scenario is checked completely before anything runs, and every problem
found is reported at once, as one `omnictrl.ConfigError` (a `ValueError`).
Its `errors` are the problems, one `ConfigError` each, whose `field`
attribute is the dotted name of the offending key (`plant.m`,
`controller.k1`, `initial.q`), whose `location` is the key or the element
at fault (`controller.b1[0]`) and whose message names the field, the value
given and what is allowed; `str()` of the error lists the messages one per
line, and its own `field` is the first one's:

```text
plant.m = -1: allowed range: > 0 and finite
controller.b1[0] = 0: allowed range: > 0 and finite (in controller.b1 = [0, 0.5, 0.5])
controller.k1 = [1, 1]: expected a list of 3 numbers, got 2 elements
sim.substeps = 2.0: expected an integer (allowed range: 1..1000)
controller.compensation = "eq8": allowed values: "eq7", "eq21", "off", "limited"
unknown key controller.k3; did you mean controller.k1?
unknown section [contoller]; did you mean [controller]?
unknown key reference.radius for reference.type = "sinusoid": it is a key of reference.type = "circle"; ...
sim.dt = 0.5: allowed range: > 0 and <= 0.1
disturbance.noise_bandwidth = 600: allowed range: > 0 and < 1 / (2 sim.dt) = 500 Hz (...)
controller.tau_min[0] = 400 > controller.tau_max[0] = 300: allowed range: tau_min <= tau_max (...)
reference.times[2] = 10: allowed range: > reference.times[1] = 10 (strictly increasing) (...)
initial.W: shape (3, 2): allowed: shape (3, controller.rbf_nodes) = (3, 11)
initial.q[0]: initial e1[0] = 0.6 lies outside the barrier bound (allowed range: |e1| < 0.5); ...
plant: the input matrix B is singular (det = 5.466e-20); m, Iv, Iw, r, L and n must give an invertible B
```

The checks come in layers with the same field names:

1. The schema: unknown sections and keys (with the nearest valid name
   suggested, or the section or reference type the key belongs to), types,
   vector lengths and every range in the tables above. This file is
   generated from that schema (`python -m omnictrl.cli.docs`).
2. The consistency of related fields: `tau_min <= tau_max`, one centre per
   node in `rbf_centres`, the shape of `initial.W`, one strictly increasing
   time per waypoint, 1..19999999 controller periods, a noise bandwidth below
   the Nyquist frequency of `dt`. A rule within one section is checked when
   the keys of that section are valid, a rule between sections when every
   section is.
3. What needs the model: an invertible B, of `[plant]` and of `[model]`
   (`|det B| > eps * max|B_ij|^3`, eps the float64 machine epsilon), and an
   initial state inside the barrier bounds; checked when the schema's
   checks pass.
4. The native core then checks the complete configuration again, as the
   last step of every load. A loaded `Scenario` remembers that it passed
   (`scenario.core_checked`), so running it does not check it again.

A file that is not valid TOML is a `ConfigError` too (with `field = ""`).
On the command line every `ConfigError` is printed on stderr,
the exit status is 2 and nothing is written.

## Feasibility warnings

A valid scenario can still ask for the impossible. `omnictrl validate` and
`omnictrl run` print warnings for that on stderr (`omnictrl: warning: ...`)
and carry on with exit status 0; `omnictrl validate --verbose` also prints
the estimates behind them, and `omnictrl.scenario.feasibility_report`
returns them. Every maximum below is taken over the run, `0 <= t <= n dt`,
sampled at up to 100001 times (and at every waypoint time).

* **Bound selection.** The paper's "Controller design" section bounds the
  state through the error bounds: with `|beta1_i| < eta1_i`,
  `|beta2_i| < eta2_i` (its Assumption 5) and `|q_r,i| < p1_i`,
  `|V_r,i| < p2_i` (Assumption 6), (11) and (12) give

      |q_i| < b1_i + p1_i + eta1_i        |V_i| < b2_i + max|alpha_i| + eta2_i

  and the paper selects `b1 = y1 - p1 - eta1`, `b2 = y2 - max|alpha| - eta2`
  for wanted state bounds y1, y2. omnictrl goes the other way and computes
  the state bounds a scenario implies: `y1 = b1 + p1 + eta1` and
  `y2 = b2 + max|alpha| + eta2`, with `p1 = max|q_r|`, `p2 = max|V_r|`,
  `V_r = S(theta_r)^T q_r'`, `eta = |beta(0)|` (the auxiliary system (10)
  stays at rest while no wheel saturates) and, from (18) inside the
  constraint set, `max|alpha| <= k1 * 0.2401 * b1 + max|q_r'| + L1 * eta1`
  per axis, where 0.2401 is the largest `|h(e, b)| / b` over `|e| < b`; the x
  and y components are combined as a Euclidean norm, since S^T rotates them
  into each other. It warns when y2 reaches beyond the span of the RBF
  network (the node centres widened by `rbf_width`), where the network
  cannot approximate G(V).
* **Reference torque.** The torque that follows the reference exactly on
  the nominal model, `tau = B^-1 (V_r' - A1 V_r - F(V_r))`; a warning names
  each wheel whose torque leaves `[tau_min, tau_max]`, with its value and
  time. Then the wheels saturate even without tracking error, beta1 and
  beta2 leave zero, and the bounds above no longer hold. (The built-in
  `paper-tight` does not warn: its reference needs less than 0.1 N·m, and
  its ±1 N·m limits bind only during the initial transient.)
* **Controller period.** `dt` times the fastest rate of the loop linearised
  at zero error: L1, L2; the error dynamics (the eigenvalues of
  `[[-k1/2, 1], [-1, -(k2/2 + 3/2)]]` per axis); the RBF adaptation
  `sqrt(rho * rbf_nodes)` and leakage `rho * rho_w`; the plant's damping
  `|a1|`, `|a3|`. A warning above 0.1, with the largest `dt` that would not
  warn: the forward-Euler controller may be inaccurate or unstable.
* **Measurement noise.** Three standard deviations of `noise.q_std` or
  `noise.V_std` above a fifth of the bound b1 or b2 of the same axis.

## Reproducibility

`omnictrl run` writes `scenario.toml` into its output directory: the
scenario fully resolved (every default filled in, `--set` overrides applied,
initial weights written inline, `sim.seed` included), after a header with
the versions of omnictrl and of its native core. Running it again,

```console
$ omnictrl run results/my/scenario.toml --out results/again
```

reproduces `trajectory.csv` bit for bit, noise included, with the same
versions of omnictrl, numpy and scipy (which draw and filter the noise).
`omnictrl show NAME_OR_FILE [--set ...]` prints the same resolved text
without running anything.

## Overrides: `--set`

Every command that takes a scenario also takes any number of
`--set SECTION.KEY=VALUE` (in Python: `overrides=[...]`). They are applied
in order, after the file is read and before it is validated, so a later one
wins and every override is checked like a value in the file.

VALUE uses TOML syntax:

```console
--set plant.m=9.5
--set controller.k1=[1,1,1]
--set 'controller.k1=[1, 1, 1]'
--set controller.compensation='"eq21"'
--set controller.compensation=eq21              # text that is not TOML is a string
--set 'controller.rbf_centres=[[0,0,0],[1,1,1]]'
--set model.m=10                                # creates [model] if it is missing
--set description='paper with a heavier robot'  # top-level keys have no section
```

Text that is not a TOML value and does not start with `[`, `{` or a quote
is taken as a string, so `eq21` and `"eq21"` are the same; a malformed list
such as `[1, 1` is an error.

## Built-in scenarios

| name | description |
|---|---|
| `paper` | The paper's simulation: every default above, 60 s. Torque limits of ±300 N·m, never reached (the torques stay near 2 N·m). |
| `paper-tight` | The same with torque limits of ±1 N·m, so that the saturation and its compensation are at work (during the initial transient). |
| `circle` | A circle of radius 1 m centred at (0, 1), through the origin, at 0.2 rad/s (a lap in 31.4 s), heading along the path; the paper's controller and initial state. |
| `lemniscate` | A figure eight 3 m × 1.5 m at `omega = 0.15` rad/s (a loop in 41.9 s), heading swinging ±0.5 rad; the paper's controller and initial state. |
| `mismatch` | The paper's simulation on a robot whose m, Iv and Iw are 30 % above the controller's `[model]` (the paper's values): m = 11.7 kg, Iv = 14.3 kg m², Iw = 0.065 kg m². |
| `noisy` | The paper's simulation with measurement noise (`q_std` 5 mm, 5 mm, 5 mrad; `V_std` 0.02 m/s, 0.02 m/s, 0.02 rad/s), a disturbance ten times the paper's and band-limited disturbance noise of 0.2 m/s² up to 2 Hz; `seed = 1`. |

They are shipped with the package, as files that hold only what differs
from the defaults (files written by omnictrl 0.1.0, with every field, load
to the same scenarios); `omnictrl show NAME` prints one in full, ready to
be saved and edited. On every one of
them the true tracking error |q − q_r| stays below b1 on every axis over
the whole run.

## Example

A heavier robot than the controller believes, tighter bounds, the eq. 21
compensation and a 20 s run, as a file:

```toml
name = "heavy"
description = "Model mismatch: the robot is 20 % heavier than the model."

[plant]
m = 10.8

[model]
m = 9.0

[controller]
b1 = [0.6, 0.6, 0.6]
tau_min = [-1.0, -1.0, -1.0]
tau_max = [1.0, 1.0, 1.0]
compensation = "eq21"

[sim]
duration = 20.0
```

or the same from the built-in scenario:

```console
$ omnictrl run paper-tight --out results/heavy \
    --set plant.m=10.8 --set model.m=9.0 --set controller.b1=[0.6,0.6,0.6] \
    --set controller.compensation=eq21 --set sim.duration=20
```

## Output of `omnictrl run`

`omnictrl run NAME_OR_FILE [--out DIR]` writes into DIR (default
`out/<scenario name>`):

| file | content |
|---|---|
| `trajectory.csv` | every column of the trajectory (SI units), one header row, one row per controller period (`--log K`: every K-th; `--log none`: no trajectory files) |
| `trajectory.parquet` | the same table |
| `metrics.json` | the run's metrics |
| `claims.json` | the paper's claims checked on the run (the barrier's e1, e2 and the true errors q - q_r, V - V_r against b1, b2; the torque limits; settling): name, passed, detail |
| `fig2_path.png` … `fig7_torque.png` | the six figures of the paper |
| `report.html` | a self-contained report: claims, metrics, figures, parameters |
| `scenario.toml` | the resolved scenario, every default filled in: `omnictrl run DIR/scenario.toml` reproduces the run |
| `.omnictrl-output.json` | the marker: which command wrote the folder, and the files it wrote |

The files are written to a temporary directory next to DIR, which is moved
into place at the end, so a failure or an interrupt never leaves partial
output. An existing DIR that is not empty is refused; `--force` replaces it
only if omnictrl wrote it (its marker lists every file in it) and never the
current folder, a home folder, a folder above them, or one holding an input
of the run. `--check` makes the exit status 1 when a claim fails.

Exit status of every command: 0 success, 1 other failure (a folder that may
not be replaced, an operating-system error, or a failed claim with
`--check`), 2 invalid scenario or command line, 130 interrupted (Ctrl-C).
"""
