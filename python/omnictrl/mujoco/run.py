"""The scenario closed on the MuJoCo robot, compared with the ideal plant.

:func:`run_mujoco` loads a scenario, builds its robot in MuJoCo
(:class:`~omnictrl.mujoco.plant.MujocoRobot`), settles it on its wheels at
the initial pose with its wheels and rollers spinning as ``V(0)`` requires,
and runs the package's controller at the controller period ``dt`` with the
torque held over each period and MuJoCo stepping ``dt / timestep`` times
in between. The scenario's disturbance ``d(t)`` is applied to the chassis
as a force and torque. The robot is the config's (its ``robot`` section:
the wheels the native core derives, ``omnictrl._core.robot_model``; none:
the paper's kiwi) with a motor's torque range per wheel, and a wheel fault
(``faults.wheel``) makes the motor of wheel ``i`` deliver ``lambda tau_i``
from its start, as in the core's simulator. The result is a
:class:`MujocoResult`, a :class:`~omnictrl.simulate.SimResult` with the
core's columns for the robot's wheels (so the metrics, figures and report
work unchanged) that also carries the ideal plant's run and the comparison
of the two. With ``out_dir`` it writes the
same files as ``omnictrl run`` plus the comparison, pictures and the MJCF.
The stepped plant it closes the loop on (the stepper, the faults it takes,
what it refuses, :func:`simulate_mujoco` for a study's run) is
:mod:`omnictrl.mujoco.loop_plant`.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _native
from ..format import format_value
from ..output.files import write_json
from ..run.loop import closed_loop
from ..run.simulate import SimResult, simulate
from ..scenario import Scenario, load_scenario
from .comparison import (
    CAPTION_COMPARISON,
    compare,
    comparison_markdown,
    comparison_rows,
    plot_comparison,
)
from .loop_plant import (
    LOOP_FAULTS,
    _robot,
    _Stepper,
    check_runnable,
    rigid_body_faults,
    simulate_mujoco,
    slip,
    wheel_fault,
)
from .model import ModelOptions, plant_coefficients

# The stepped plant's parts are defined in loop_plant.py; their names stay
# importable from here, where they lived before.
__all__ = [
    "LOOP_FAULTS",
    "MujocoResult",
    "check_runnable",
    "compare",
    "rigid_body_faults",
    "run_mujoco",
    "simulate_mujoco",
    "slip",
    "wheel_fault",
]

FloatArray = NDArray[np.float64]

#: Files :func:`run_mujoco` writes besides the six figures (``video`` adds ``robot.gif``).
OUTPUT_FILES: tuple[str, ...] = (
    "scenario.toml",
    "model.xml",
    "trajectory.csv",
    "trajectory.parquet",
    "ideal_trajectory.csv",
    "metrics.json",
    "claims.json",
    "comparison.json",
    "comparison.md",
    "mujoco_vs_ideal.png",
    "frames.png",
    "report.html",
)

#: Report caption of ``frames.png``.
CAPTION_FRAMES = (
    "MuJoCo rendering at evenly spaced times: the robot, the reference path (red, "
    "arrow at the reference pose) and the path travelled so far (blue)."
)


@dataclass(frozen=True, eq=False)
class MujocoResult(SimResult):
    """A MuJoCo run: a :class:`SimResult` plus its ideal-plant twin.

    Attributes
    ----------
    ideal : SimResult or None
        The same scenario on the ideal plant (``omnictrl.simulate``).
    comparison : dict
        Metrics side by side and the largest differences, see :func:`compare`.
    files : dict of str to Path
        Files written by :func:`run_mujoco` (empty without ``out_dir``).
    diagnostics : dict
        Chassis height, tilt and wheel contacts during the run, timings,
        rendering status.
    xml : str
        The MJCF of the robot.
    frames : list of ndarray, shape (height, width, 3), uint8
        Rendered frames for the strip in the report (empty if not rendered).
    video_frames : list of ndarray, shape (height, width, 3), uint8
        Rendered frames for the GIF (empty without ``video``).
    gif_frame_ms : int
        Display time of a GIF frame, ms.
    """

    ideal: SimResult | None = field(default=None, repr=False)
    comparison: dict[str, Any] = field(default_factory=dict, repr=False)
    files: dict[str, Path] = field(default_factory=dict, repr=False)
    diagnostics: dict[str, Any] = field(default_factory=dict, repr=False)
    xml: str = field(default="", repr=False)
    frames: list[Any] = field(default_factory=list, repr=False)
    video_frames: list[Any] = field(default_factory=list, repr=False)
    gif_frame_ms: int = 100

    @property
    def report_title(self) -> str:
        """Title of the HTML report."""
        return f"omnictrl report — {self.name} on the MuJoCo robot"

    def summary_lines(self) -> list[str]:
        """A few lines for the terminal: speed and the distance to the ideal plant."""
        d = self.diagnostics
        lines = [
            f"MuJoCo: {d.get('wall_time_s', math.nan):.2f} s wall for "
            f"{self.info.get('n_steps', 0) * self.info.get('dt', 0.0):g} s simulated "
            f"({d.get('real_time_factor', math.nan):.1f}x real time); "
            f"rendering: {d.get('rendering', 'off')}"
        ]
        if self.comparison:
            dq = self.comparison["max_abs_diff"]["q"]
            lines.append(
                "largest |q_mujoco - q_ideal| = ("
                + ", ".join(f"{x:.3g}" for x in dq)
                + ") (m, m, rad); see comparison.md"
            )
        return lines

    def write_extras(
        self, out: str | Path, figures: dict[str, Path]
    ) -> list[tuple[str, list[Any]]]:
        """Write what a MuJoCo run adds to the ideal plant's outputs.

        Writes ``model.xml`` and, when present, ``ideal_trajectory.csv``,
        ``comparison.json``, ``comparison.md``, ``mujoco_vs_ideal.png``,
        ``frames.png`` and ``robot.gif`` into ``out``; adds the pictures to
        ``figures`` (for the report).

        Parameters
        ----------
        out : str or Path
            Existing output directory.
        figures : dict of str to Path
            The report's figures; updated in place.

        Returns
        -------
        list of (str, str)
            Report sections ``(heading, tables)``: the comparison with the
            ideal plant and the MuJoCo diagnostics.
        """
        from ..output.page import Table

        out = Path(out)
        written: dict[str, Path] = {}

        def put(name: str) -> Path:
            written[name] = out / name
            return written[name]

        put("model.xml").write_text(self.xml, encoding="utf-8")
        sections: list[tuple[str, list[Table]]] = []
        if self.ideal is not None and self.comparison:
            self.ideal.to_pandas().to_csv(put("ideal_trajectory.csv"), index=False)
            write_json(put("comparison.json"), self.comparison)
            put("comparison.md").write_text(comparison_markdown(self.comparison), encoding="utf-8")
            fig = plot_comparison(self, self.ideal)
            fig.savefig(put("mujoco_vs_ideal.png"), dpi=110)
            figures[CAPTION_COMPARISON] = written["mujoco_vs_ideal.png"]
            metric_rows, diff_rows = comparison_rows(self.comparison)
            sections.append(
                (
                    "MuJoCo robot against the ideal plant",
                    [
                        Table(["metric", "MuJoCo", "ideal plant"], _cells(metric_rows)),
                        Table(["MuJoCo − ideal difference", "max abs", "RMS"], _cells(diff_rows)),
                    ],
                )
            )
        diag_rows = [(k, format_value(v)) for k, v in self.diagnostics.items()]
        sections.append(("MuJoCo run", [Table(["quantity", "value"], _cells(diag_rows))]))
        if self.frames:
            from .render import write_strip

            write_strip(self.frames, put("frames.png"), columns=3)
            figures[CAPTION_FRAMES] = written["frames.png"]
        if self.video_frames:
            from .render import write_gif

            write_gif(self.video_frames, put("robot.gif"), frame_ms=self.gif_frame_ms)
        self.files.update(written)
        return sections


def _resolve(scenario: Scenario | str | Path, overrides: Sequence[str]) -> Scenario:
    if isinstance(scenario, Scenario):
        return scenario.with_overrides(list(overrides)) if overrides else scenario.validate()
    return load_scenario(scenario, overrides=list(overrides))


def run_mujoco(
    scenario: Scenario | str | Path,
    *,
    out_dir: str | Path | None = None,
    video: bool = False,
    frames: bool | None = None,
    compare_ideal: bool = True,
    overrides: Sequence[str] = (),
    options: ModelOptions | None = None,
    settle_time: float = 0.3,
    frame_interval: float = 0.5,
    image_size: tuple[int, int] = (480, 360),
    strip_frames: int = 6,
    gif_frame_ms: int = 100,
    progress: Callable[[int, int], None] | None = None,
    **changes: Any,
) -> MujocoResult:
    """Run a scenario with the controller closed on the MuJoCo robot.

    Parameters
    ----------
    scenario : Scenario, str or Path
        Scenario (object, built-in name or TOML file).
    out_dir : str or Path, optional
        Directory to write into (created if missing): everything
        ``omnictrl run`` writes (``scenario.toml``, ``trajectory.csv``,
        ``trajectory.parquet``, ``metrics.json``, ``claims.json``, the six
        figures, ``report.html``) plus ``model.xml``,
        ``ideal_trajectory.csv``, ``comparison.json``, ``comparison.md``,
        ``mujoco_vs_ideal.png``, ``frames.png`` and, with ``video``,
        ``robot.gif``. Nothing is written without it.
    video : bool
        Render every recorded frame for an animated GIF (``robot.gif``).
    frames : bool, optional
        Render the strip of frames (``frames.png``); default: when writing
        ``out_dir`` or with ``video``. Rendering is skipped, with a note in
        the diagnostics, when no OpenGL backend works.
    compare_ideal : bool
        Also run the ideal plant and compare.
    overrides : sequence of str
        Scenario overrides ``section.key=value``.
    options : ModelOptions, optional
        MuJoCo model options (defaults: :class:`ModelOptions()`).
    settle_time : float
        Settling time on the wheels before t = 0, s.
    frame_interval : float
        Time between recorded states (GIF frames), s.
    image_size : tuple of int
        ``(width, height)`` of a frame, pixels.
    strip_frames : int
        Frames in ``frames.png``, evenly spaced over the run.
    gif_frame_ms : int
        Display time of a GIF frame, ms.
    progress : callable, optional
        Called as ``progress(rows_done, rows)`` every 100 rows of the loop.
    **changes
        :class:`ModelOptions` fields to change, e.g. ``n_rollers=12``.

    Returns
    -------
    MujocoResult
        The trajectory (the core's columns for the robot's wheels,
        ``round(duration / dt) + 1`` rows), its ideal-plant twin and their
        comparison.

    Raises
    ------
    ImportError
        If MuJoCo is not installed.
    ConfigError
        If the scenario is invalid, or asks for what the MuJoCo loop cannot
        do (see :func:`check_runnable`).
    """
    from .gl import gl_backend

    resolved = _resolve(scenario, overrides)
    config = resolved.to_config()
    opts = options if options is not None else ModelOptions()
    if changes:
        opts = opts.with_(**changes)
    check_runnable(config, opts)
    want_strip = bool(frames if frames is not None else (out_dir is not None or video))
    render_wanted = bool(video or want_strip)
    backend = gl_backend() if render_wanted else None  # before MuJoCo is imported
    os.environ.setdefault("MPLBACKEND", "Agg")
    robot = _robot(config, opts)
    n_wheels = robot.n_wheels
    dt = float(config["sim"]["dt"])
    n_steps = round(float(config["sim"]["duration"]) / dt)
    robot.place(config["initial"]["q"], config["initial"]["V"], settle_time=settle_time)
    stepper = _Stepper(
        robot, config, n_steps, dt, fault=wheel_fault(config, n_wheels), slip=slip(config)
    )
    recorder = None
    if render_wanted and backend is not None:
        from .render import FrameRecorder

        recorder = FrameRecorder(robot.data, every=max(1, round(frame_interval / dt)))
    on_row = recorder
    if progress is not None:
        report, rows = progress, n_steps + 1

        def on_row(k: int, t: float) -> None:
            if recorder is not None:
                recorder(k, t)
            if k % 100 == 0 or k == rows - 1:
                report(k + 1, rows)

    start = time.perf_counter()
    log = closed_loop(config, stepper, on_row=on_row)
    wall = time.perf_counter() - start
    duration = n_steps * dt

    import mujoco

    if robot.geometry.name == "kiwi":
        coeffs = plant_coefficients(config["plant"])
    else:  # the core's figures for another robot (no b1, b2)
        rm = _native.core().robot_model(dict(config))
        a_mat, k_mat = np.asarray(rm["A"]), np.asarray(rm["K"])
        coeffs = {
            "a1": float(a_mat[0, 0]),
            "a2": float(k_mat[0, 0]),
            "a3": float(a_mat[2, 2]),
            "b1": 0.0,
            "b2": 0.0,
            "B": np.asarray(rm["B"]),
        }
    g = robot.geometry
    contacts = np.asarray(stepper.contacts, dtype=np.float64).reshape(-1, n_wheels)
    unknown = [math.nan] * n_wheels
    diagnostics: dict[str, Any] = {
        "wall_time_s": wall,
        "real_time_factor": duration / wall if wall > 0 else math.inf,
        "height_min_m": float(np.min(stepper.height)) if stepper.height else math.nan,
        "height_max_m": float(np.max(stepper.height)) if stepper.height else math.nan,
        "tilt_max_rad": float(np.max(stepper.tilt)) if stepper.tilt else math.nan,
        "wheel_contact_fraction": (
            np.mean(contacts >= 1, axis=0).tolist() if contacts.size else unknown
        ),
        "wheel_slip_rms_m_s": (
            np.sqrt(np.mean(np.square(stepper.slip), axis=0)).tolist() if stepper.slip else unknown
        ),
        "wheel_slip_max_m_s": (
            np.max(np.abs(stepper.slip), axis=0).tolist() if stepper.slip else unknown
        ),
        "rendering": "off",
    }
    info: dict[str, Any] = {
        "n_steps": n_steps,
        "dt": dt,
        "a1": coeffs["a1"],
        "a2": coeffs["a2"],
        "a3": coeffs["a3"],
        "b1": coeffs["b1"],
        "b2": coeffs["b2"],
        "B": np.asarray(coeffs["B"]).tolist(),
        "wheels": n_wheels,
        "robot": g.name,
        "first_violation_t": log.first_violation_t,
        "first_invalid_t": log.first_invalid_t,
        "plant_model": "mujoco",
        "mujoco_version": str(mujoco.__version__),
        "mujoco": {
            "rollers": f"{opts.n_rollers} {opts.roller_shape} per wheel",
            "rolling_radius_ripple": g.radius_ripple,
            "timestep": opts.timestep,
            "substeps": stepper.substeps,
            "solref": list(opts.solref),
            "friction": opts.friction,
            "impratio": opts.impratio,
            "integrator": opts.integrator,
            "wall_time_s": wall,
            "real_time_factor": diagnostics["real_time_factor"],
        },
    }
    base = SimResult(
        data=log.data,
        columns=tuple(log.columns),
        params=resolved.parameters(),
        name=resolved.name,
        info=info,
        scenario=resolved,
    )
    ideal = simulate(resolved) if compare_ideal else None
    comparison = compare(base, ideal) if ideal is not None else {}
    if comparison:
        info["vs_ideal"] = {
            "max_abs_q_diff": comparison["max_abs_diff"]["q"],
            "max_abs_V_diff": comparison["max_abs_diff"]["V"],
            "max_abs_tau_diff": comparison["max_abs_diff"]["tau"],
        }

    strip: list[Any] = []
    movie: list[Any] = []
    if render_wanted and (recorder is None or not recorder.qpos):
        diagnostics["rendering"] = (
            "unavailable (no OpenGL backend renders offscreen; see omnictrl.mujoco.gl)"
        )
    elif recorder is not None:
        from .render import render_frames

        count = len(recorder.qpos)
        picks = (
            np.unique(np.linspace(0, count - 1, max(1, strip_frames)).round().astype(int))
            if want_strip
            else np.zeros(0, dtype=int)
        )
        chosen = list(range(count)) if video else picks.tolist()
        t_grid = np.asarray(base.t)
        images = render_frames(
            robot.model,
            [recorder.qpos[i] for i in chosen],
            times=[recorder.times[i] for i in chosen],
            q_ref=np.asarray(base.vec("q_ref")),
            t_ref=t_grid,
            path=np.asarray(base.vec("q")),
            t_path=t_grid,
            size=image_size,
        )
        by_index = dict(zip(chosen, images, strict=True))
        strip = [by_index[i] for i in picks.tolist()]
        movie = images if video else []
        diagnostics["rendering"] = f"{len(images)} frames ({backend})"

    result = MujocoResult(
        data=base.data,
        columns=base.columns,
        params=base.params,
        name=base.name,
        info=base.info,
        scenario=resolved,
        ideal=ideal,
        comparison=comparison,
        diagnostics=diagnostics,
        xml=robot.xml,
        frames=strip,
        video_frames=movie,
        gif_frame_ms=int(gif_frame_ms),
    )
    if out_dir is not None:
        _write_outputs(Path(out_dir), resolved=resolved, result=result)
    return result


def _write_outputs(out: Path, *, resolved: Scenario, result: MujocoResult) -> None:
    """Everything ``omnictrl run`` writes, plus :meth:`MujocoResult.write_extras`."""
    from ..analysis.claims import check_claims
    from ..output import report

    out.mkdir(parents=True, exist_ok=True)
    metrics = result.metrics()
    claims = check_claims(result, metrics)
    written = report.write_run(
        out, scenario=resolved, result=result, metrics=metrics, claims=claims
    )
    result.files.update(written)


def _cells(rows: Any) -> list[list[str]]:
    """Table rows as lists of cell texts."""
    return [[str(c) for c in row] for row in rows]
