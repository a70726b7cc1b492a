"""Regenerate the robots page: ``docs/robots.md`` and ``docs/img/robots_*.png``.

Draws the three wheel presets (``kiwi``, ``omni4``, ``mecanum4``) with their
sign conventions, tabulates the body-frame model the core derives for each
(``omnictrl._core.robot_model``), identifies the input matrix B on the MuJoCo
robot of each preset (and on the 16-roller mecanum with stiffer contacts),
runs the paper's controller with both allocations and the three baselines on
every robot with the scenario's limits and with tight ones, sweeps the limit
down to where the paper's controller fails, and runs a wheel that dies at
20 s on every robot, the controller told of it or not. It then writes the
page, every number in it filled in from these runs.

Usage::

    python benchmarks/robots.py                 # rewrite docs/robots.md and its figures
    python benchmarks/robots.py --out /tmp/rob  # write robots.md and img/ elsewhere
    python benchmarks/robots.py --no-mujoco     # skip the identification (quick check)

About 90 s on one core, 70 s of it MuJoCo.
"""

from __future__ import annotations

import argparse
import io
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np
import omnictrl
from omnictrl.experiments.compare import ComparisonResult, ControllerRun, compare
from omnictrl.experiments.controllers import PAPER_OPTIONS, ControllerSpec
from robots_page import (
    ALLOCATIONS,
    AXES,
    BASELINES,
    FAULT_START,
    FAULT_WHEEL,
    IDENTIFICATIONS,
    LIMITS,
    MAX_PNG_BYTES,
    PEAK_FROM,
    ROBOTS,
    ROOT,
    SEED,
    SWEEP,
    Row,
    Study,
    document,
    limit_name,
    unwrap,
)


def scenario_for(name: str, preset: str, limit: float | None = None, **values: Any) -> Any:
    """A built-in scenario on another robot, with symmetric limits and further changes."""
    changes: dict[str, Any] = {"robot.preset": preset, **values}
    if limit is not None:
        n = 3 if preset == "kiwi" else 4
        changes["controller.tau_min"] = (-limit,) * n
        changes["controller.tau_max"] = (limit,) * n
    return omnictrl.load_scenario(name).with_values(changes)


def paper_law(allocation: str) -> ControllerSpec:
    """The paper's controller with the given allocation."""
    return ControllerSpec(
        name=f"blf-dsc, {allocation}",
        description=f"the paper's controller, {allocation} allocation",
        settings={**PAPER_OPTIONS, "allocation": allocation},
        kind="paper",
    )


# --------------------------------------------------------------------------
# Runs
# --------------------------------------------------------------------------


def row_of(run: ControllerRun, peak_from: float = PEAK_FROM) -> Row:
    """Scores of one run: the true errors, saturation, unmet demand."""
    res, m = run.result, run.metrics
    assert res is not None and m is not None, run.name
    cols, data = list(res.columns), res.data
    t = data[:, cols.index("t")]
    err = np.stack([data[:, cols.index(a)] - data[:, cols.index(a + "_ref")] for a in AXES], 1)
    late = t >= peak_from
    bad = m["first_violation_t"]
    inside = t < (bad if bad is not None else np.inf)  # up to leaving the constraint set
    unmet = [float(np.max(np.abs(data[inside, cols.index("unmet_" + a)]))) for a in AXES]
    return Row(
        status=run.status,
        note=run.note,
        rms=float(m["rms_error_last_total"]),
        rms_axes=[float(x) for x in m["rms_error_last"]],
        peak=[float(x) for x in np.max(np.abs(err[late]), axis=0)],
        sat=float(m["sat_fraction"]),
        unmet=unmet,
        first_violation=m["first_violation_t"],
        t=t,
        error=err,
    )


def rows(result: ComparisonResult) -> dict[str, Row]:
    """Every controller's row of a comparison."""
    return {r.name: row_of(r) for r in result.runs}


def run_models(study: Study) -> None:
    """The derived model of each preset, and the kiwi's closed form (5)."""
    for _, preset, _ in ROBOTS:
        cfg = scenario_for("paper", preset).to_config()
        study.models[preset] = omnictrl._core.robot_model(cfg)
    p = omnictrl.load_scenario("paper").to_config()["plant"]
    d1 = 3 * p["Iw"] + 2 * p["m"] * p["r"] ** 2
    d2 = 3 * p["Iw"] * p["L"] ** 2 + p["Iv"] * p["r"] ** 2
    study.closed_form = {
        "a1": -3 * p["c"] / d1,
        "a2": 2 * p["m"] * p["r"] ** 2 / d1,
        "a3": -3 * p["c"] * p["L"] ** 2 / d2,
        "b1": p["n"] * p["r"] / d1,
        "b2": p["n"] * p["r"] * p["L"] / d2,
    }
    c, b = study.closed_form, study.models["kiwi"]["B"]
    s3 = math.sqrt(3.0)
    b5 = [[-c["b1"], -c["b1"], 2 * c["b1"]], [s3 * c["b1"], -s3 * c["b1"], 0.0], [c["b2"]] * 3]
    assert np.allclose(b, b5, rtol=1e-12, atol=0), "the kiwi's B is not (5)"


def run_study(*, mujoco: bool, log: Callable[[str], None]) -> Study:
    """Every run of the page."""
    study = Study()
    start = time.perf_counter()
    run_models(study)
    specs = [paper_law(a) for a in ALLOCATIONS]
    for name, preset, _ in ROBOTS:
        for limit in LIMITS:
            log(f"{preset}, limits {limit_name(limit)}")
            sc = scenario_for(name, preset, limit)
            study.main[preset, limit_name(limit)] = rows(
                compare(sc, controllers=[*specs, *BASELINES], name=preset)
            )
        for limit in SWEEP:
            sc = scenario_for(name, preset, limit)
            study.sweep[preset, limit] = rows(compare(sc, controllers=specs, name=preset))
    log("a dead wheel")
    fault = {"faults.wheel": FAULT_WHEEL, "faults.wheel_effectiveness": 0.0}
    fault["faults.wheel_start"] = FAULT_START
    for _, preset, _ in ROBOTS:
        sound = compare(scenario_for("omni4-wheel-fault", preset, **{"faults.wheel": 0}))
        study.sound[preset] = row_of(sound.runs[0], FAULT_START)
        for allocation in ALLOCATIONS:
            for known in (False, True):
                sc = scenario_for(
                    "omni4-wheel-fault",
                    preset,
                    **fault,
                    **{"faults.wheel_known": known, "controller.allocation": allocation},
                )
                result = compare(sc, controllers=["blf-dsc"], name=preset)
                study.fault[preset, allocation, known] = row_of(result.runs[0], FAULT_START)
    study.seconds["closed loop"] = time.perf_counter() - start
    if mujoco:
        from omnictrl.mujoco import identify

        start = time.perf_counter()
        for label, preset, changes in IDENTIFICATIONS:
            log(f"MuJoCo identification: {label}")
            study.ident[label] = identify(
                "paper", wheels=preset, duration=30.0, seed=SEED, **changes
            )
        study.seconds["MuJoCo"] = time.perf_counter() - start
    return study


# --------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------


def save_png(fig: Any, path: Path, *, dpi: int = 90) -> int:
    """Save a figure as a palette PNG (small enough to commit); returns its size, bytes."""
    from PIL import Image

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    buffer.seek(0)
    with Image.open(buffer) as image:
        small = image.convert("RGB").quantize(colors=256, method=Image.Quantize.FASTOCTREE)
        small.save(path, format="PNG", optimize=True)
    size = path.stat().st_size
    if size > MAX_PNG_BYTES:
        print(f"warning: {path.name} is {size} bytes", file=sys.stderr)
    return size


def draw_robot(ax: Any, preset: str, model: dict[str, Any]) -> None:
    """One preset seen from above: chassis, wheels, d_i, rollers, body axes, yaw."""
    from matplotlib.patches import Circle, FancyArrowPatch, Polygon, Rectangle

    wheels = model["wheels"]
    if preset == "mecanum4":
        h = abs(wheels[0]["position"][0])
        ax.add_patch(
            Rectangle((-h - 0.07, -h + 0.07), 2 * h + 0.14, 2 * h - 0.14, fc="0.9", ec="0.4")
        )
    else:
        ax.add_patch(Circle((0, 0), 0.42, fc="0.9", ec="0.4"))
    for i, w in enumerate(wheels):
        p, d = np.array(w["position"]), np.array(w["direction"])
        a = np.array([-d[1], d[0]])  # z × d, the wheel's axle
        half_len, half_w = 1.6 * w["radius"], 0.03
        corners = [
            p + s * half_len * d + q * half_w * a for s, q in ((1, 1), (-1, 1), (-1, -1), (1, -1))
        ]
        ax.add_patch(Polygon(corners, fc="0.25", ec="k", zorder=3))
        gamma = w["roller_angle"]
        if gamma != 0.0:  # the contact roller's axle u = cos(gamma) d + sin(gamma) a
            u = math.cos(gamma) * d + math.sin(gamma) * a
            for s in (-0.55, 0.0, 0.55):
                c = p + s * half_len * d
                ax.plot(
                    *np.array([c - 0.045 * u, c + 0.045 * u]).T, color="tab:orange", lw=2, zorder=4
                )
        ax.add_patch(
            FancyArrowPatch(
                tuple(p),
                tuple(p + 0.2 * d),
                arrowstyle="-|>",
                mutation_scale=14,
                color="tab:blue",
                lw=2,
                zorder=5,
            )
        )
        label = str(i + 1) + ("  " + ("FL", "FR", "RL", "RR")[i] if preset == "mecanum4" else "")
        out = p / np.linalg.norm(p)
        ax.text(
            *(p + 0.13 * out - 0.07 * d),
            label,
            ha="center",
            va="center",
            fontsize=10,
            weight="bold",
        )
    for vec, name in (((0.22, 0.0), "x"), ((0.0, 0.22), "y")):
        ax.add_patch(
            FancyArrowPatch(
                (0, 0), vec, arrowstyle="-|>", mutation_scale=12, color="k", lw=1.5, zorder=5
            )
        )
        ax.text(vec[0] * 1.2 + 0.01, vec[1] * 1.2 + 0.01, name, fontsize=11)
    ax.add_patch(
        FancyArrowPatch(
            (0.09, -0.03),
            (-0.03, 0.09),
            connectionstyle="arc3,rad=0.5",
            arrowstyle="-|>",
            mutation_scale=10,
            color="tab:red",
            lw=1.5,
            zorder=5,
        )
    )
    ax.text(-0.14, -0.1, "+θ, ω", color="tab:red", fontsize=9)
    ax.set_xlim(-0.65, 0.65)
    ax.set_ylim(-0.65, 0.65)
    ax.set_aspect("equal")
    ax.set_title(f"{preset} ({len(wheels)} wheels)")
    ax.set_xlabel("body x (m)")


def figure_presets(study: Study, path: Path) -> int:
    """The three presets side by side."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13.0, 4.8), constrained_layout=True)
    for ax, (_, preset, _) in zip(axes, ROBOTS, strict=True):
        draw_robot(ax, preset, study.models[preset])
    axes[0].set_ylabel("body y (m)")
    fig.suptitle(
        "Drive directions d_i (blue: a positive wheel speed moves the chassis along +d_i), "
        "contact-roller axles (orange), wheel numbers"
    )
    size = save_png(fig, path)
    plt.close(fig)
    return size


def figure_identification(study: Study, path: Path) -> int:
    """Relative error of every entry of the identified B, per model."""
    import matplotlib.pyplot as plt

    labels = list(study.ident)
    fig, axes = plt.subplots(
        1, len(labels), figsize=(3.3 * len(labels), 3.2), constrained_layout=True
    )
    for ax, label in zip(np.atleast_1d(axes), labels, strict=True):
        err = 100 * np.asarray(study.ident[label].relative_error("B"))
        ax.imshow(err, cmap="RdBu_r", vmin=-3, vmax=3)
        for (i, j), v in np.ndenumerate(err):
            ax.text(j, i, f"{v:+.2f}", ha="center", va="center", fontsize=9)
        ax.set_xticks(range(err.shape[1]), [f"w{j + 1}" for j in range(err.shape[1])])
        ax.set_yticks(range(3), ["x", "y", "θ"])
        ax.set_title(f"{label}\nmax {np.max(np.abs(err)):.2f} %", fontsize=10)
    fig.suptitle(
        "Identified B on MuJoCo against the derived B: error of each entry, % of its row's largest"
    )
    size = save_png(fig, path)
    plt.close(fig)
    return size


def figure_fault(study: Study, path: Path) -> int:
    """Pose error of the three robots with wheel 1 dead from 20 s (optimal allocation)."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(9.0, 7.0), sharex=True, constrained_layout=True)
    units = ("m", "m", "rad")
    for k, ax in enumerate(axes):
        for c, (_, preset, _) in enumerate(ROBOTS):
            for known, style in ((False, "-"), (True, ":")):
                row = study.fault[preset, "optimal", known]
                told = "told" if known else "not told"
                end = (row.first_violation or np.inf) + 0.5  # the lost kiwi only to just after
                keep = row.t <= end
                label = f"{preset}, {told}"
                ax.plot(row.t[keep], row.error[keep, k], style, color=f"C{c}", lw=1.2, label=label)
        ax.axhline(0.5, color="k", ls="--", lw=0.8)
        ax.axhline(-0.5, color="k", ls="--", lw=0.8)
        ax.axvline(FAULT_START, color="tab:red", lw=0.8)
        ax.set_ylim(-0.6, 0.6)
        ax.set_ylabel(f"{AXES[k]} − {AXES[k]}_r ({units[k]})".replace("theta", "θ"))
    axes[0].legend(ncol=3, fontsize=8, loc="lower left")
    axes[-1].set_xlabel("t (s)")
    axes[0].set_title(
        f"Wheel {FAULT_WHEEL} dead from t = {FAULT_START:g} s (red); bounds ±0.5 dashed"
    )
    size = save_png(fig, path)
    plt.close(fig)
    return size


def write_figures(study: Study, img: Path) -> list[Path]:
    """Every figure of the page."""
    img.mkdir(parents=True, exist_ok=True)
    paths = [img / "robots_presets.png", img / "robots_fault_errors.png"]
    figure_presets(study, paths[0])
    figure_fault(study, paths[1])
    if study.ident:
        paths.append(img / "robots_identification.png")
        figure_identification(study, paths[2])
    return paths


# --------------------------------------------------------------------------
# The page
# --------------------------------------------------------------------------


def main(argv: Sequence[str] | None = None) -> int:
    """Run every case and write the page and its figures.

    Parameters
    ----------
    argv : sequence of str, optional
        Command-line arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success.
    """
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--out",
        type=Path,
        default=ROOT / "docs",
        help="directory of robots.md; figures go to its img/ (default docs/)",
    )
    parser.add_argument("--no-mujoco", action="store_true", help="skip the MuJoCo identification")
    args = parser.parse_args(argv)

    def log(message: str) -> None:
        print(message, file=sys.stderr, flush=True)

    start = time.perf_counter()
    from omnictrl.mujoco import mujoco_available

    study = run_study(mujoco=not args.no_mujoco and mujoco_available(), log=log)
    out: Path = args.out
    figures = write_figures(study, out / "img")
    wall = time.perf_counter() - start
    text = unwrap(document(study, figures, wall))
    (out / "robots.md").write_text(text, encoding="utf-8")
    for path in [out / "robots.md", *figures]:
        print(f"wrote {path}")
    print(f"in {wall:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
