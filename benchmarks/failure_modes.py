"""What breaks the paper's controller: the fault study of ``paper``, in ``docs/failure-modes.md``.

Runs :func:`omnictrl.experiments.faults.fault_study` on the ``paper``
scenario (60 s, every fault from 20 s on, every fault at its default sizes,
the paper's controller, its quadratic ablation and the three baselines, four
runs per cell with their own seeds) and, on MuJoCo, the floor's slip during
the first seconds. The page's explanations quote the measured figures; the
claims they make (who holds, who is lost, who comes back) are checked
against the study, and the script stops if one no longer holds.

Usage::

    python benchmarks/failure_modes.py                  # rewrite docs/failure-modes.md
    python benchmarks/failure_modes.py --out /tmp/f.md  # write it elsewhere
    python benchmarks/failure_modes.py --samples 1      # a quicker, rougher run
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import pandas as pd
from omnictrl.experiments.faults import DEFAULT_FAULT_CONTROLLERS, FaultStudy, fault_study
from omnictrl.output.study_reports import write_faults
from omnictrl.scenario.faults import FAULT_KINDS

ROOT = Path(__file__).resolve().parents[1]
PAPER = "blf-dsc"

#: Where the faults start in the 60 s run, s.
START = 20.0

#: A peak error beyond this, m, and not back in the band: the robot is gone.
LOST_M = 10.0

#: The paper's law with an extension that acts only when something goes
#: wrong (the measurement front end), each in its own column.
VARIANTS = ("blf-dsc-recovery", "blf-dsc-gate", "blf-dsc-observer", "blf-dsc-guarded")

#: The paper's law with the recovery (the bounds re-open).
RECOVERY = "blf-dsc-recovery"

#: Margin over b1 a run with recovery may peak at, m, besides the fault's
#: own displacement, where another controller comes back.
RUNAWAY_MARGIN_M = 0.1

#: ... or this many times the best other controller's peak, if larger.
RUNAWAY_RATIO = 1.2

#: Where the recovery alone is known to exceed the runaway limit (the
#: page says so, with the figure, and the script checks that the guarded
#: variant, with the gate, does not).
RUNAWAY_MISSES = (("stuck", 10.0),)

#: The faults that move the measured or the reference pose by their size.
DISPLACING = ("outliers", "reference_jump")

#: The controllers of the study: the paper's, its variants, the others.
STUDY_CONTROLLERS = (PAPER, *VARIANTS, *(k for k in DEFAULT_FAULT_CONTROLLERS if k != PAPER))

#: The largest ratio of a variant's peak error to the paper's (or its own
#: without a fault) allowed where the paper's controller holds.
PEAK_SLACK = 1.05


class Cells:
    """The study's cells, looked up by (fault, size, controller)."""

    def __init__(self, study: FaultStudy) -> None:
        self.frame = study.cells()
        self.index = self.frame.set_index(["fault", "size", "controller"])

    def get(self, fault: str, size: float, controller: str = PAPER) -> pd.Series:
        return self.index.loc[(fault, float(size), controller)]

    def held(self, fault: str, size: float, controller: str = PAPER) -> bool:
        return bool(self.get(fault, size, controller)["hold_rate"] == 1.0)

    def lost(self, fault: str, size: float, controller: str = PAPER) -> bool:
        """No run held and none came back into the band."""
        c = self.get(fault, size, controller)
        return bool(c["hold_rate"] == 0.0 and c["recovered"] == 0)

    def back(self, fault: str, size: float, controller: str) -> bool:
        """Every run came back into the band (held or not)."""
        c = self.get(fault, size, controller)
        return bool(c["recovered"] == c["runs"] - c["not_run"])

    def peak(self, fault: str, size: float, controller: str = PAPER) -> str:
        return f"{self.get(fault, size, controller)['peak_error_m']:.3g} m"


def check(claim: bool, text: str) -> str:
    """``text``, if the study bears it out; otherwise stop."""
    if not claim:
        raise SystemExit(f"the study no longer shows: {text}")
    return text


def explanations(c: Cells) -> dict[str, str]:
    """What happens and why, fault by fault, with the measured figures."""
    n = "the paper's controller"
    return {
        "delay": check(
            c.held("delay", 64)
            and c.get("delay", 64)["peak_error_m"] < c.get("none", 0)["peak_error_m"],
            f"Up to 64 periods late, {n} holds, and its error even falls "
            f"({c.peak('none', 0)} fault-free, {c.peak('delay', 64)} at 64 ms): with the paper's "
            "gains the loop is slow next to 64 ms, and a pose compared with the current reference "
            "acts as a feed-forward of the reference's motion.",
        )
        + check(
            not c.held("delay", 64, "cascade-pi"),
            " The cascade PI, whose inner wheel-speed loops are fast, loses its bounds at 64 "
            "periods: a delay costs the phase margin of the fastest loop.",
        ),
        "missed": check(
            c.held("missed", 0.9) and c.lost("missed", 1.0),
            f"Missing 90 % of the periods (the last torque held) keeps {n} inside its bounds, "
            f"with the error grown to {c.peak('missed', 0.9)} from {c.peak('none', 0)}. "
            "With every period missed from 20 s the wheels keep "
            "the torque of 20 s for good, the disturbance is no longer rejected and every "
            "controller is lost.",
        ),
        "jitter": check(
            c.held("jitter", 9e-4),
            "A torque up to 0.9 ms late in its 1 ms period changes nothing measurable: the "
            "loop's bandwidth is far below 1 kHz.",
        ),
        "encoders": check(
            c.held("encoders", 2048) and c.lost("encoders", 1024),
            "With the velocity estimated from wheel counts over one period, one count of a "
            "1024-count encoder at 1 kHz is 2π/1024 rad per ms, 6.1 rad/s of wheel speed or "
            "about 0.3 m/s of the robot's: the measured velocity error jumps by that much from "
            f"one period to the next, crosses the bound b2 = 0.5 m/s, and {n} is lost (peak "
            f"{c.peak('encoders', 1024)}). 2048 counts hold.",
        )
        + check(
            c.back("encoders", 1024, "quadratic"),
            f" The quadratic ablation, the same law without the barrier, stays on the reference "
            f"({c.peak('encoders', 1024, 'quadratic')}): the barrier is what is lost once the "
            "measured error leaves the constraint set. A robot builder should count on the "
            "motor side of the gearbox, filter the velocity, or run the loop slower than the "
            "count rate.",
        ),
        "dropout": check(
            c.held("dropout", 0.99) and c.lost("dropout", 1.0),
            f"Holding the last pose for 99 % of the periods (the velocity still arrives) holds "
            f"({c.peak('dropout', 0.99)}). A pose lost for good leaves the controller with a "
            "frozen pose: it drives the velocity error to zero against a reference it cannot "
            "see move away, and every controller drifts off.",
        ),
        "outliers": check(
            c.held("outliers", 0.45)
            and c.lost("outliers", 1.0)
            and c.back("outliers", 1.0, "quadratic"),
            "A spike of 0.45 m in 1 % of the periods holds: one period of a large barrier "
            "gradient moves the robot little. A spike of 1 m puts the measured error beyond "
            f"b1 = 0.5 m, where the tan-type barrier is not defined: {n} saturates and is lost "
            f"({c.peak('outliers', 1.0)}), where the quadratic ablation and the baselines do "
            f"not notice ({c.peak('outliers', 1.0, 'quadratic')}). Reject outliers before the "
            "controller, or choose b1 with a margin for the worst spike.",
        ),
        "bias": check(
            c.held("bias", 0.45),
            "A biased pose moves the robot by the bias, for every controller (they track what "
            f"they measure): 0.45 m of bias is {c.peak('bias', 0.45)} of true error, within "
            "the bound. Nothing in the loop can see a bias; only another sensor can.",
        ),
        "stuck": check(
            c.held("stuck", 3.0) and c.lost("stuck", 10.0),
            f"A pose frozen for 3 s holds ({c.peak('stuck', 3.0)}); frozen for 10 s, the "
            "reference moves away unseen until the true error crosses its bound, and the "
            "jump back into the controller's view when the sensor recovers lies outside the "
            "constraint set.",
        ),
        "torque_limit": check(
            c.held("torque_limit", 3e-4) and c.lost("torque_limit", 1e-4),
            "The paper's limits are ±300 N·m but its reference needs less than 0.1 N·m per "
            "wheel once it tracks: drives delivering 0.09 N·m still hold "
            f"({c.peak('torque_limit', 3e-4)}); "
            "at 0.03 N·m no controller can follow the reference's accelerations. The auxiliary "
            "system does not help: it is driven by the controller's own limit, which the "
            "drives' lower one does not change.",
        ),
        "payload": check(
            c.held("payload", 81.0),
            f"Ten times the mass and inertia (81 kg added) holds, with the error grown to "
            f"{c.peak('payload', 81.0)}: the RBF network and the low gains absorb a model "
            "error this large at these accelerations.",
        ),
        "pulse": check(
            c.held("pulse", 30.0)
            and not c.held("pulse", 10.0, "computed-torque")
            and c.lost("pulse", 50.0)
            and c.back("pulse", 50.0, "computed-torque"),
            f"Here the barrier earns its keep: a push of 30 m/s² for 0.2 s leaves {n} inside "
            f"its bounds ({c.peak('pulse', 30.0)}) because its gain grows as the error nears "
            "the bound, while the computed torque and the sliding mode already leave theirs "
            f"at 10 m/s² ({c.peak('pulse', 10.0, 'computed-torque')}). At 50 m/s² the push "
            f"carries the state out of the set and {n} never comes back "
            f"({c.peak('pulse', 50.0)}), while the computed torque, out of bounds, comes back "
            f"({c.peak('pulse', 50.0, 'computed-torque')} at worst).",
        ),
        "reference_jump": check(
            c.held("reference_jump", 0.45)
            and c.lost("reference_jump", 0.6)
            and c.back("reference_jump", 0.6, "quadratic"),
            "A jump of 0.45 m is tracked again; a jump of 0.6 m starts outside b1 = 0.5 m and "
            f"{n} is lost ({c.peak('reference_jump', 0.6)}), while every other law simply "
            "tracks the new reference. Jumps larger than the bound need a reference that is "
            "planned, not stepped.",
        ),
        "wheel": check(
            c.held("wheel", 0.2) and c.lost("wheel", 0.0),
            f"A wheel at 20 % of its torque holds ({c.peak('wheel', 0.2)}); a dead wheel of "
            "this three-wheeled robot leaves B of rank 2 and no controller can hold every "
            "direction. A four-wheeled robot holds it (docs/robots.md).",
        ),
    }


def held_or_back(c: Cells, fault: str, size: float, controller: str) -> bool:
    """Every run held its bounds or came back into the band."""
    return c.held(fault, size, controller) or c.back(fault, size, controller)


def extensions(c: Cells, study: FaultStudy) -> list[str]:
    """The section on the variants, every claim checked against the study."""
    cells = [(f, s) for f, sizes in (("none", (0.0,)), *study.faults) for s in sizes]
    kept = [(f, s) for f, s in cells if c.held(f, s)]
    worst: dict[str, tuple[float, str]] = {}
    for k in VARIANTS:
        clean = c.get("none", 0.0, k)["peak_error_m"]
        for f, s in kept:
            mine, paper = c.get(f, s, k)["peak_error_m"], c.get(f, s)["peak_error_m"]
            check(c.held(f, s, k), f"{k} holds wherever {PAPER} holds ({f} {s:g})")
            ratio = mine / max(paper, clean)
            if ratio > worst.get(k, (0.0, ""))[0]:
                worst[k] = (ratio, f"{f} {s:g}")
        check(
            worst[k][0] <= PEAK_SLACK,
            f"{k}'s peak is within {PEAK_SLACK - 1:.0%} of {PAPER}'s (or of its own without a "
            f"fault) wherever {PAPER} holds ({worst[k][0]:.4f} at {worst[k][1]})",
        )
    others = [k for k in (k.name for k in study.controllers) if k != PAPER and k not in VARIANTS]
    b1 = 0.5
    recovers, bounded, exempt = [], [], []
    misses: list[tuple[str, float, float, float]] = []
    for f, s in cells:
        if f == "none":
            continue
        back = [k for k in others if c.back(f, s, k)]
        if not back:
            exempt.append(f"{f} {s:g}")
            continue
        check(
            held_or_back(c, f, s, RECOVERY),
            f"{RECOVERY} comes back wherever another controller does ({f} {s:g}: "
            f"{', '.join(back)} back; {RECOVERY} at {c.peak(f, s, RECOVERY)})",
        )
        recovers.append((f, s))
        displacement = s if f in DISPLACING else 0.0
        best_peak = min(c.get(f, s, k)["peak_error_m"] for k in back)
        limit = max(b1 + RUNAWAY_MARGIN_M + displacement, RUNAWAY_RATIO * best_peak)
        mine = c.get(f, s, RECOVERY)["peak_error_m"]
        if mine > limit:
            misses.append((f, s, mine, limit))
        else:
            bounded.append((f, s, mine / limit))
    check(
        {(f, s) for f, s, _, _ in misses} <= set(RUNAWAY_MISSES),
        f"{RECOVERY} stays within its runaway limit everywhere but at "
        + ", ".join(f"{f} {s:g}" for f, s in RUNAWAY_MISSES)
        + " (missed at: "
        + ", ".join(f"{f} {s:g} ({m:.3g} m > {x:.3g} m)" for f, s, m, x in misses)
        + ")",
    )
    for f, s in RUNAWAY_MISSES:
        check(
            c.get(f, s, "blf-dsc-guarded")["peak_error_m"]
            <= RUNAWAY_RATIO * min(c.get(f, s, k)["peak_error_m"] for k in others),
            f"blf-dsc-guarded stays within the runaway limit at {f} {s:g}",
        )
    named = [
        ("outliers", 1.0, "blf-dsc-gate"),
        ("encoders", 1024, "blf-dsc-observer"),
        ("reference_jump", 0.6, RECOVERY),
        ("pulse", 50.0, RECOVERY),
        ("stuck", 10.0, "blf-dsc-guarded"),
    ]
    named_rows = []
    for f, s, k in named:
        check(held_or_back(c, f, s, k), f"{k} holds or comes back at {f} {s:g}")
        rivals = [x for x in others if x != k]
        best_k = min(rivals, key=lambda x: c.get(f, s, x)["peak_error_m"])
        ratio = c.get(f, s, k)["peak_error_m"] / c.get(f, s, best_k)["peak_error_m"]
        held = "held" if c.held(f, s, k) else "back in the band"
        named_rows.append(
            f"| {f} {s:g} | {k} | {held}, {c.peak(f, s, k)} | {c.peak(f, s)} | "
            f"{best_k}, {c.peak(f, s, best_k)} | {ratio:.2f} |"
        )
    worst_ratio = max(bounded, key=lambda x: x[2])
    recovery = [
        "**The recovery** (`recovery = true`, docs/funnels.md): when the measured error "
        "would leave its set, the bound of that axis re-opens to hold it with a margin, "
        "then shrinks back to the nominal bound. Wherever another controller comes back "
        f"into the band ({len(recovers)} cells), {RECOVERY} comes back too, and its peak "
        f"true error stays below the larger of b1 + {RUNAWAY_MARGIN_M:g} m plus the fault's "
        f"own displacement and {RUNAWAY_RATIO:g} times the best peak of those that came back "
        f"(at worst {100 * worst_ratio[2]:.0f} % of that limit, at {worst_ratio[0]} "
        f"{worst_ratio[1]:g}). "
        "Where no controller comes back ("
        + (", ".join(exempt) or "nowhere")
        + ") nothing is claimed: there every law is lost or, with a biased pose, held off "
        "the reference by the bias. "
        + "".join(
            f"**Missed at {f} {s:g}**: {RECOVERY} comes back but peaks at {m:.3g} m, above "
            f"the limit of {x:.3g} m: blind for the whole freeze, the re-opened barrier pushes "
            "harder against the frozen error than the quadratic law does (its cross term "
            "grows with lambda1 near the re-opened bound), and the robot drifts further. "
            f"With the gate as well (blf-dsc-guarded), which replaces the stale poses by the "
            f"model's prediction, it peaks at {c.peak(f, s, 'blf-dsc-guarded')}. "
            for f, s, m, x in misses
        ),
        "",
        "The five cases that lose the paper's controller, each with the extension meant for it:",
        "",
        "| fault | with | result | blf-dsc | best other | peak / best other |",
        "|---|---|---|---|---|---:|",
        *named_rows,
        "",
        f"Where the variant holds, its peak is the paper's law's own tracking error without "
        f"a fault ({c.peak('none', 0.0)}), which the baselines, tuned tighter, beat with or "
        "without the fault: the ratio in the last column then measures the gains, not the "
        "fault.",
    ]
    gate = check(
        held_or_back(c, "outliers", 1.0, "blf-dsc-gate"),
        "**The outlier gate** (`frontend_gate = true`, docs/frontend.md) checks each pose "
        "against the nominal model's one-step prediction and replaces a sample beyond "
        "the gate by the prediction: with it the 1 m spikes that lose the paper's "
        f"controller ({c.peak('outliers', 1.0)}) never reach the law "
        f"({c.peak('outliers', 1.0, 'blf-dsc-gate')}).",
    )
    observer = check(
        held_or_back(c, "encoders", 1024, "blf-dsc-observer"),
        "**The wheel-speed observer** (`frontend_observer = true`) estimates the wheel "
        "speeds from the encoder angles with the model and the applied torque instead of "
        "the counts over one period: 1024 counts/rev, which lose the paper's controller "
        f"({c.peak('encoders', 1024)}), hold ({c.peak('encoders', 1024, 'blf-dsc-observer')}).",
    )
    return [
        *recovery,
        "",
        gate,
        "",
        observer,
        "",
        f"None loses what {PAPER} holds: wherever it holds its bounds, each variant "
        f"holds them too ({len(kept)} cells). The peak error there is at most "
        + ", ".join(f"{100 * (r - 1):+.1f} % ({k}, at {where})" for k, (r, where) in worst.items())
        + f" against the larger of {PAPER}'s and the variant's own without a fault. (A pose "
        "held for 90 % of the periods lowers the paper's peak below its fault-free one, as a "
        "delay does; the gate, which replaces the held poses by the model's prediction, keeps "
        "the fault-free peak. The observer lags a little behind fine encoders, which the "
        "counts over one period follow closely.) With nothing gone wrong the gate hands the "
        "measurements on unchanged.",
    ]


def best(c: Cells, fault: str, size: float, controllers: Sequence[str]) -> str:
    """The controller with the highest hold rate at ``size``, then the most runs back in
    the band, then the lowest peak error."""

    def rank(k: str) -> tuple[float, float, float]:
        r = c.get(fault, size, k)
        return (-r["hold_rate"], -r["recovered"], r["peak_error_m"])

    k = min(controllers, key=rank)
    r = c.get(fault, size, k)
    back = "" if r["hold_rate"] == 1.0 or r["recovered"] == 0 else ", back in the band"
    return f"{k} ({100 * r['hold_rate']:.0f} % held{back}, {c.peak(fault, size, k)})"


def slip_section(samples: int) -> tuple[str, FaultStudy | None]:
    """The MuJoCo slip study, and its paragraph."""
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return "MuJoCo is not installed: the slip was not measured.\n", None
    from omnictrl.mujoco import MujocoPlant

    study = fault_study(
        "paper",
        faults={"slip": (0.1, 0.01, 0.001)},
        controllers=[PAPER, "computed-torque"],
        samples=1,
        start=0.0,
        overrides=["sim.duration=10"],
        plant=MujocoPlant(),
    )
    cells = Cells(study)
    lines = [
        "On MuJoCo, the floor's friction is lowered from the start of a 10 s run of `paper`, "
        "while the robot corrects its initial error of 0.4 m (the largest accelerations of "
        "the run).",
        "",
        "| friction left | controller | held | peak error |",
        "|---:|---|---:|---:|",
    ]
    for fault, size in (("none", 0.0), ("slip", 0.1), ("slip", 0.01), ("slip", 0.001)):
        for k in (PAPER, "computed-torque"):
            r = cells.get(fault, size, k)
            left = "1 (dry)" if fault == "none" else f"{size:g}"
            held = f"{r['held']}/{r['runs']}"
            lines.append(f"| {left} | {k} | {held} | {r['peak_error_m']:.3g} m |")
    lines += [
        "",
        "One run per cell (the slip is deterministic). The outcome is not monotonic in the "
        "friction: the wheels' grip changes how far the initial correction carries the robot, "
        "and with it the peak error. After the first seconds the paper's reference asks for "
        "a few cm/s² only: a slippery floor matters most while the robot corrects a large "
        "error.",
    ]
    return "\n".join(lines) + "\n", study


def page(study: FaultStudy, slip: str, figure: str, wall_s: float) -> str:
    """The text of ``docs/failure-modes.md``."""
    c = Cells(study)
    text = explanations(c)
    controllers = [s.name for s in study.controllers]
    out = [
        "# Failure modes: what breaks the paper's controller, and what does better",
        "",
        "<!-- generated by benchmarks/failure_modes.py; do not edit by hand -->",
        "",
        "A robot meets late and missing measurements, quantised encoders, a heavier load, a "
        "weak wheel, a push. This page injects each of them into the paper's scenario and "
        "says which the guarantee survives, for the paper's controller (`blf-dsc`), the same "
        "controller with bounds that re-open (`blf-dsc-recovery`), behind the measurement "
        "front end's outlier gate (`blf-dsc-gate`), with its wheel-speed observer "
        "(`blf-dsc-observer`) and with all three (`blf-dsc-guarded`), the same law with "
        "quadratic instead of "
        "barrier Lyapunov terms (`quadratic`) and the three baselines. Rerun it with "
        "`omnictrl faults paper --controllers " + ",".join(STUDY_CONTROLLERS) + "` (the same "
        "study) or on your own scenario; the faults and their keys are in docs/scenarios.md.",
        "",
        "## How it was measured",
        "",
        f"- `paper` (60 s at 1 kHz), each fault from t = {START:g} s to the end (a push lasts "
        "0.2 s, a stuck sensor its size), at three sizes from harmless to fatal.",
        f"- {study.samples} runs per cell, each with its own `sim.seed`: the random faults "
        "(missed periods, jitter, dropouts, outliers) differ between them; the others are "
        "deterministic and give the same run each time.",
        "- **held**: the true errors stayed inside |q − q_r| < b1 = 0.5 m (rad) and "
        "|V − V_r| < b2 = 0.5 m/s (rad/s) for the whole run, as the share of runs with its "
        "95 % Wilson interval in the CSV. **peak**: the largest |q_i − q_r,i| after the "
        "fault's start (median over the runs). **recovery**: the time until every axis is "
        f"back within {study.band:g} of the reference for good.",
        f"- The study took {wall_s:.0f} s of wall time for {len(study.results)} runs.",
        "",
        "## The short answer",
        "",
        "| fault | what | held at | not held at | best at the largest size |",
        "|---|---|---|---|---|",
    ]
    for name, sizes in study.faults:
        kind = FAULT_KINDS[name]
        held = [s for s in sizes if c.held(name, s)]
        lost = [s for s in sizes if not c.held(name, s)]
        unit = f" {kind.unit}" if kind.unit else ""
        out.append(
            f"| {name} | {kind.doc} | "
            + (", ".join(f"{s:g}{unit}" for s in held) or "—")
            + " | "
            + (", ".join(f"{s:g}{unit}" for s in lost) or "—")
            + f" | {best(c, name, sizes[-1], controllers)} |"
        )
    out += [
        "",
        "The pattern: the barrier makes the controller stiff inside its constraint set and "
        "undefined outside it. Disturbances that stay inside (a push, a heavy load, a slow or "
        "late sensor) it rejects better than the baselines; anything that puts the "
        "**measured** error outside the set even once (a spike, a jump, a quantised velocity, "
        "a push too hard) loses it for good, where the quadratic ablation and the baselines "
        "come back. Choose b1 and b2 with a margin for the sensors' worst error, clean the "
        "measurements before the controller, and plan the reference.",
        "",
        "## Never lost: the recovery and the front end",
        "",
        *extensions(c, study),
        "",
        "## Fault by fault",
        "",
    ]
    for name, _ in study.faults:
        out += [f"### {name}", "", text[name], ""]
    out += [
        "## Every cell",
        "",
        f"![hold rate and peak error of every cell]({figure})",
        "",
        "| fault | size | " + " | ".join(controllers) + " |",
        "|---|---:|" + "---:|" * len(controllers),
    ]
    for (fault, size), group in c.frame.groupby(["fault", "size"], sort=False):
        unit = FAULT_KINDS[fault].unit if fault in FAULT_KINDS else ""
        cells = []
        for k in controllers:
            r = group[group["controller"] == k].iloc[0]
            lost = r["recovery_s"] == math.inf
            cells.append(
                f"{r['held']}/{r['runs']} · {r['peak_error_m']:.2g}{' lost' if lost else ''}"
            )
        label = "—" if fault == "none" else f"{size:g} {unit}".strip()
        out.append(f"| {fault} | {label} | " + " | ".join(cells) + " |")
    out += [
        "",
        "Each cell: runs that held / runs · median peak error after the fault, m; *not back*: "
        f"farther than {study.band:g} from the reference at the end of the run; *lost*: that, "
        f"and a peak error beyond {LOST_M:g} m (the robot gone).",
        "",
        "## Slip, on MuJoCo",
        "",
        slip,
    ]
    return "\n".join(out)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "failure-modes.md")
    parser.add_argument("--samples", type=int, default=4)
    args = parser.parse_args(argv)
    os.environ.setdefault("MPLBACKEND", "Agg")
    start = time.perf_counter()
    study = fault_study("paper", controllers=STUDY_CONTROLLERS, samples=args.samples, start=START)
    wall = time.perf_counter() - start
    slip, _ = slip_section(args.samples)
    figure = "img/failure_modes.png"
    with tempfile.TemporaryDirectory() as tmp:
        write_faults(study, Path(tmp))
        target = args.out.parent / figure
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(Path(tmp) / "heatmaps.png", target)
    args.out.write_text(page(study, slip, figure, wall), encoding="utf-8")
    print(f"wrote {args.out} ({len(study.results)} runs in {wall:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
