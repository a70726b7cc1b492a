"""Every validation rule, fed as a bad file through the command line.

Each case is a scenario file with one mistake. ``omnictrl validate FILE`` and
``omnictrl run FILE --out DIR`` must both exit with status 2, name the field,
the value given and what is allowed on stderr, print nothing on stdout and
write nothing. Feasibility warnings, by contrast, go to stderr with exit 0.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from omnictrl.cli import main

#: A valid waypoint reference, for the cases that break one of its keys.
_WAYPOINTS = 'type = "waypoints"\nposes = [[0, 0, 0], [1, 1, 0.5]]\ntimes = [0, 20]\n'

# (case id, file text, field named by the error, fragments the message must contain)
BAD_FILES: list[tuple[str, str, str, tuple[str, ...]]] = [
    # unknown keys and sections, with the nearest valid name
    (
        "unknown-key",
        "[controller]\nk3 = [1, 1, 1]\n",
        "controller.k3",
        ("unknown key controller.k3; did you mean controller.k1?",),
    ),
    (
        "unknown-key-abbreviation",
        "[plant]\nmass = 9\n",
        "plant.mass",
        ("unknown key plant.mass; did you mean plant.m?",),
    ),
    (
        "unknown-key-misspelt",
        "[sim]\nduraton = 5\n",
        "sim.duraton",
        ("did you mean sim.duration?",),
    ),
    (
        "unknown-key-other-section",
        "[plant]\ndt = 0.01\n",
        "plant.dt",
        ("unknown key plant.dt; did you mean sim.dt?",),
    ),
    (
        "unknown-key-other-reference-type",
        "[reference]\nradius = 1.0\n",
        "reference.radius",
        ('for reference.type = "sinusoid"', 'it is a key of reference.type = "circle"'),
    ),
    (
        "unknown-key-top-level",
        'nmae = "x"\n',
        "nmae",
        ("unknown key nmae; did you mean name?",),
    ),
    (
        "unknown-section",
        "[contoller]\nk1 = [1, 1, 1]\n",
        "contoller",
        ("unknown section [contoller]; did you mean [controller]?",),
    ),
    # wrong types
    (
        "type-string-for-number",
        '[plant]\nm = "heavy"\n',
        "plant.m",
        ('plant.m = "heavy"', "expected a number", "allowed range: > 0"),
    ),
    ("type-bool", "[plant]\nm = true\n", "plant.m", ("plant.m = true", "expected a number")),
    (
        "type-float-for-int",
        "[sim]\nsubsteps = 2.0\n",
        "sim.substeps",
        ("sim.substeps = 2.0", "expected an integer", "1..1000"),
    ),
    (
        "type-number-for-vector",
        "[controller]\nk1 = 1\n",
        "controller.k1",
        ("controller.k1 = 1", "expected a list of 3 numbers"),
    ),
    (
        "type-element",
        '[controller]\nk2 = [0.1, "a", 0.1]\n',
        "controller.k2",
        ('controller.k2[1] = "a"', "expected a number"),
    ),
    (
        "type-enum",
        "[controller]\ncompensation = 7\n",
        "controller.compensation",
        ("controller.compensation = 7", 'allowed values: "eq7", "eq21", "off"'),
    ),
    (
        "type-enum-value",
        '[reference]\ntype = "helix"\n',
        "reference.type",
        ('reference.type = "helix"', '"sinusoid", "circle", "lemniscate", "waypoints"'),
    ),
    (
        "type-table",
        "plant = 9\n",
        "plant",
        ("plant = 9", "expected a table [plant]"),
    ),
    (
        "type-date",
        "[sim]\nduration = 2024-01-01\n",
        "sim.duration",
        ("sim.duration = 2024-01-01", "expected a number"),
    ),
    (
        "type-circle-radius",
        '[reference]\ntype = "circle"\nradius = [1.0]\n',
        "reference.radius",
        ("reference.radius = [1.0]", "expected a number"),
    ),
    # wrong vector lengths
    (
        "length-short",
        "[controller]\nk1 = [1, 1]\n",
        "controller.k1",
        ("controller.k1 = [1, 1]", "expected a list of 3 numbers, got 2 elements"),
    ),
    (
        "length-long",
        "[initial]\nq = [0, 0, 0, 0]\n",
        "initial.q",
        ("initial.q = [0, 0, 0, 0]", "got 4 elements"),
    ),
    (
        "length-empty",
        "[noise]\nV_std = []\n",
        "noise.V_std",
        ("noise.V_std = []", "got 0 elements"),
    ),
    (
        "length-vec2",
        '[reference]\ntype = "circle"\ncentre = [0, 0, 0]\n',
        "reference.centre",
        ("reference.centre = [0, 0, 0]", "expected a list of 2 numbers, got 3"),
    ),
    (
        "length-pose",
        '[reference]\ntype = "waypoints"\nposes = [[0, 0, 0], [1, 1]]\ntimes = [0, 20]\n',
        "reference.poses",
        ("reference.poses[1] = [1, 1]", "3 numbers [x, y, theta]", "got 2"),
    ),
    (
        "length-times",
        '[reference]\ntype = "waypoints"\nposes = [[0, 0, 0], [1, 1, 0]]\ntimes = [0, 10, 20]\n',
        "reference.times",
        ("reference.times = [0.0, 10.0, 20.0]", "3 times for 2 poses", "one time per pose"),
    ),
    (
        "length-weights",
        "[initial]\nW = [[0, 0], [0, 0], [0, 0]]\n",
        "initial.W",
        ("initial.W: shape (3, 2)", "(3, controller.rbf_nodes) = (3, 11)"),
    ),
    # non-positive physical parameters
    *(
        (
            f"physical-{key}",
            f"[plant]\n{key} = {value}\n",
            f"plant.{key}",
            (f"plant.{key} = {value}: allowed range: > 0 and finite",),
        )
        for key, value in (
            ("m", "0"),
            ("L", "-0.4"),
            ("r", "0.0"),
            ("Iv", "-11"),
            ("Iw", "0"),
            ("c", "-0.02"),
            ("n", "0"),
        )
    ),
    (
        "physical-model",
        "[model]\nIv = 0\n",
        "model.Iv",
        ("model.Iv = 0: allowed range: > 0 and finite",),
    ),
    (
        "physical-not-finite",
        "[plant]\nm = inf\n",
        "plant.m",
        ("plant.m = inf: allowed range: > 0 and finite",),
    ),
    # non-positive bounds, gains and step
    (
        "bound-b1",
        "[controller]\nb1 = [0.5, 0, 0.5]\n",
        "controller.b1",
        ("controller.b1[1] = 0: allowed range: > 0", "(in controller.b1 = [0.5, 0, 0.5])"),
    ),
    (
        "bound-b2",
        "[controller]\nb2 = [0.5, 0.5, -0.5]\n",
        "controller.b2",
        ("controller.b2[2] = -0.5: allowed range: > 0",),
    ),
    (
        "gain-L1",
        "[controller]\nL1 = [0, 20, 20]\n",
        "controller.L1",
        ("controller.L1[0] = 0: allowed range: > 0",),
    ),
    ("dt-zero", "[sim]\ndt = 0\n", "sim.dt", ("sim.dt = 0: allowed range: > 0 and <= 0.1",)),
    (
        "dt-negative",
        "[sim]\ndt = -0.001\n",
        "sim.dt",
        ("sim.dt = -0.001: allowed range: > 0 and <= 0.1",),
    ),
    (
        "duration-zero",
        "[sim]\nduration = 0\n",
        "sim.duration",
        ("sim.duration = 0: allowed range: > 0",),
    ),
    (
        "duration-too-short",
        "[sim]\nduration = 0.0004\n",
        "sim.duration",
        ("sim.duration = 0.0004", "0 controller periods", "allowed range: 1..19999999 periods"),
    ),
    (
        "circle-radius",
        '[reference]\ntype = "circle"\nradius = 0\n',
        "reference.radius",
        ("reference.radius = 0: allowed range: > 0",),
    ),
    (
        "lemniscate-a",
        '[reference]\ntype = "lemniscate"\na = -1.5\n',
        "reference.a",
        ("reference.a = -1.5: allowed range: > 0",),
    ),
    (
        "noise-std",
        "[noise]\nq_std = [0, -0.01, 0]\n",
        "noise.q_std",
        ("noise.q_std[1] = -0.01: allowed range: >= 0",),
    ),
    (
        "noise-bandwidth",
        "[disturbance]\nnoise_bandwidth = 0\n",
        "disturbance.noise_bandwidth",
        ("disturbance.noise_bandwidth = 0: allowed range: > 0",),
    ),
    # dt larger than the sanity limit, and what depends on it
    (
        "dt-sanity-limit",
        "[sim]\ndt = 0.2\n",
        "sim.dt",
        ("sim.dt = 0.2: allowed range: > 0 and <= 0.1",),
    ),
    (
        "noise-bandwidth-nyquist",
        "[sim]\ndt = 0.01\n[disturbance]\nnoise_bandwidth = 50\n",
        "disturbance.noise_bandwidth",
        ("disturbance.noise_bandwidth = 50", "< 1 / (2 sim.dt) = 50 Hz"),
    ),
    # limits with min > max
    (
        "tau-min-above-max",
        "[controller]\ntau_min = [-1, 2, -1]\ntau_max = [1, 1, 1]\n",
        "controller.tau_min",
        (
            "controller.tau_min[1] = 2 > controller.tau_max[1] = 1",
            "allowed range: tau_min <= tau_max",
        ),
    ),
    (
        "centre-range-reversed",
        "[controller]\nrbf_centre_range = [1, -1]\n",
        "controller.rbf_centre_range",
        ("controller.rbf_centre_range = [1, -1]: allowed range: lo < hi",),
    ),
    (
        "times-not-increasing",
        '[reference]\ntype = "waypoints"\nposes = [[0, 0, 0], [1, 1, 0], [2, 0, 0]]\n'
        "times = [0, 10, 10]\n",
        "reference.times",
        ("reference.times[2] = 10", "> reference.times[1] = 10 (strictly increasing)"),
    ),
    (
        "rbf-nodes-range",
        "[controller]\nrbf_nodes = 65\n",
        "controller.rbf_nodes",
        ("controller.rbf_nodes = 65: allowed range: 1..64",),
    ),
    # an initial error outside the barrier bounds
    (
        "initial-e1",
        "[initial]\nq = [1.0, 0.0, 0.0]\n",
        "initial.q",
        ("initial.q[0]: initial e1[0] = 1 lies outside the barrier bound", "|e1| < 0.5"),
    ),
    (
        "initial-e1-from-beta1",
        "[initial]\nbeta1 = [0.0, 0.0, -0.3]\n",
        "initial.q",
        ("initial.q[2]: initial e1[2] = 0.6", "|e1| < 0.5"),
    ),
    (
        "initial-e1-waypoints",
        f"[reference]\n{_WAYPOINTS}[initial]\nq = [0.0, 0.7, 0.0]\n",
        "initial.q",
        ("initial.q[1]: initial e1[1] = 0.7", "|e1| < 0.5"),
    ),
    (
        "initial-e2",
        "[initial]\nV = [5.0, 0.1, 0.1]\n",
        "initial.V",
        ("initial.V[0]: initial e2[0] =", "lies outside the barrier bound", "|e2| < 0.5"),
    ),
    # a singular input matrix B
    (
        "singular-B",
        "[plant]\nIv = 1e20\n",
        "plant",
        ("plant: the input matrix B is singular", "invertible B"),
    ),
    (
        "singular-B-model",
        "[model]\nn = 1e-200\n",
        "model",
        ("model: the input matrix B is singular",),
    ),
    # numbers so large that the model's coefficients or the number of periods overflow
    (
        "overflow-wheel-radius",
        "[plant]\nr = 1e200\n",
        "plant",
        ("plant: the input matrix B is singular",),
    ),
    (
        "overflow-gear-ratio",
        "[model]\nn = 1e300\n",
        "model",
        ("model: the input matrix B is singular",),
    ),
    (
        "overflow-periods",
        "[sim]\nduration = 1e300\ndt = 1e-10\n",
        "sim.duration",
        ("sim.duration = 1e+300: with sim.dt = 1e-10 that is inf controller periods",),
    ),
    (
        "overflow-spline",
        '[reference]\ntype = "waypoints"\nposes = [[0, 0, 0], [1, 0, 0]]\ntimes = [0, 1e-300]\n',
        "reference.times",
        ("reference.times = [0.0, 1e-300]: the spline through reference.poses overflows",),
    ),
    # a disturbance as a sum of sinusoids: one row per sinusoid in all three keys
    (
        "length-disturbance-rows",
        "[disturbance]\namplitude = [[0.01, 0.01, 0.01], [0.02, 0, 0]]\n",
        "disturbance.omega",
        ("1 row(s) for the 2 row(s) of disturbance.amplitude",),
    ),
    (
        "length-disturbance-row",
        "[disturbance]\namplitude = [[0.01, 0.01], [0.02, 0, 0]]\n",
        "disturbance.amplitude",
        ("disturbance.amplitude[0]", "3 numbers"),
    ),
    (
        "length-disturbance-too-many-rows",
        "[disturbance]\namplitude = " + str([[0.01, 0.0, 0.0]] * 9) + "\n",
        "disturbance.amplitude",
        ("9 rows: allowed range: 1..8 rows of 3 numbers",),
    ),
    # not TOML at all
    ("not-toml", "[plant\nm = 1\n", "", ("not valid TOML",)),
    ("duplicate-key", "[plant]\nm = 1\nm = 2\n", "", ("not valid TOML",)),
]


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


#: The cases whose file has more than one error: every one is reported, one per line.
ERROR_LINES: dict[str, int] = {
    # omega and phase both have one row for the two of amplitude
    "length-disturbance-rows": 2,
}


def _check_error(err: str, field: str, fragments: tuple[str, ...], lines: int = 1) -> None:
    assert err.startswith("omnictrl: error: "), err
    assert err.count("\n") == lines, err  # one line per error: no traceback
    assert "Traceback" not in err
    assert field in err
    for fragment in fragments:
        assert fragment in err, f"{fragment!r} not in {err!r}"


@pytest.mark.parametrize(
    ("text", "field", "fragments", "lines"),
    [(*case[1:], ERROR_LINES.get(case[0], 1)) for case in BAD_FILES],
    ids=[case[0] for case in BAD_FILES],
)
def test_bad_file_is_refused_by_validate_and_run(
    text: str,
    field: str,
    fragments: tuple[str, ...],
    lines: int,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")

    code, out, err = _run(capsys, "validate", str(path))
    assert code == 2 and out == ""
    _check_error(err, field, fragments, lines)

    target = tmp_path / "results" / "bad"
    code, out, err = _run(capsys, "run", str(path), "--out", str(target))
    assert code == 2 and out == ""
    _check_error(err, field, fragments, lines)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]  # nothing written


def test_every_rule_family_is_covered() -> None:
    families = {case[0].split("-")[0] for case in BAD_FILES}
    assert {
        "unknown",
        "type",
        "length",
        "physical",
        "bound",
        "dt",
        "tau",
        "initial",
        "singular",
    } <= families


# --------------------------------------------------------------------------
# Feasibility warnings: stderr, exit 0
# --------------------------------------------------------------------------

# (case id, overrides on a built-in scenario, fragments of the warning)
WARNINGS: list[tuple[str, str, list[str], tuple[str, ...]]] = [
    (
        "reference-torque",
        "paper-tight",
        ["controller.tau_min=[-0.05,-0.05,-0.05]", "controller.tau_max=[0.05,0.05,0.05]"],
        ("reference torque:", "limits [-0.05, 0.05]", "beyond controller.tau_min/tau_max"),
    ),
    (
        "bound-selection",
        "paper",
        ["controller.rbf_width=0.1", "controller.rbf_centre_range=[-0.2,0.2]"],
        (
            "bound selection:",
            "|q| < y1 = b1 + p1 + eta1 = [2, 1.5, 1.5]",
            "|V| < y2 = b2 + max|alpha| + eta2",
            "span [-0.3, 0.3]",
        ),
    ),
    (
        "controller-period",
        "circle",
        ["sim.dt=0.01"],
        ("controller period:", "dt * rate = 0.2 > 0.1"),
    ),
    (
        "measurement-noise",
        "noisy",
        ["noise.q_std=[0.05,0.005,0.005]"],
        ("measurement noise: noise.q_std", "3 std = 0.15 vs controller.b1[0] = 0.5"),
    ),
]


@pytest.mark.parametrize(
    ("base", "overrides", "fragments"),
    [case[1:] for case in WARNINGS],
    ids=[case[0] for case in WARNINGS],
)
def test_feasibility_warnings_go_to_stderr_with_exit_0(
    base: str, overrides: list[str], fragments: tuple[str, ...], capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["validate", base]
    for o in overrides:
        argv += ["--set", o]
    code, out, err = _run(capsys, *argv)
    assert code == 0 and out == "ok\n"
    assert err.startswith("omnictrl: warning: ")
    assert "omnictrl: error" not in err
    for fragment in fragments:
        assert fragment in err, f"{fragment!r} not in {err!r}"


@pytest.mark.parametrize("name", ["paper", "paper-tight", "circle", "lemniscate", "mismatch"])
def test_builtins_validate_without_warnings(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(capsys, "validate", name) == (0, "ok\n", "")


def test_run_warns_and_still_writes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("omnictrl._core")
    path = tmp_path / "starved.toml"
    path.write_text(
        "[controller]\ntau_min = [-0.05, -0.05, -0.05]\ntau_max = [0.05, 0.05, 0.05]\n"
        "[sim]\nduration = 1\n",
        encoding="utf-8",
    )
    out_dir = tmp_path / "out"
    code, _, err = _run(capsys, "run", str(path), "--out", str(out_dir))
    assert code == 0, err
    assert "omnictrl: warning: reference torque:" in err
    assert (out_dir / "trajectory.csv").is_file() and (out_dir / "scenario.toml").is_file()
