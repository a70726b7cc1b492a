"""The studies from Python (compare, monte_carlo, sweep, faults), the plants, the layers."""

from __future__ import annotations

import pickle
import subprocess
import sys
from pathlib import Path
from typing import ClassVar

import omnictrl
import pytest
from omnictrl.cli import main
from omnictrl.cli.common import PLANTS, plant_named
from omnictrl.errors import ConfigError
from omnictrl.experiments.compare import ComparisonResult
from omnictrl.experiments.engine import ThreadExecutor, evaluate
from omnictrl.experiments.faults import FaultStudy
from omnictrl.experiments.montecarlo import StudyResult, Variation
from omnictrl.experiments.sweep import GridAxis, SweepResult
from omnictrl.mujoco import MujocoPlant
from omnictrl.mujoco.run import LOOP_FAULTS
from omnictrl.output.study_reports import (
    faults_markdown,
    monte_carlo_markdown,
    sweep_markdown,
    write_sweep,
)
from omnictrl.run.plants import RIGID_BODY, Plant, RigidBodyPlant, as_plant
from omnictrl.scenario import load_scenario
from omnictrl.scenario.faults import FAULT_KINDS

SHORT = ["sim.duration=1"]


# --------------------------------------------------------------------------
# the package's face
# --------------------------------------------------------------------------


def test_the_studies_are_public_from_the_package_and_listed() -> None:
    for name in ("compare", "monte_carlo", "sweep", "faults", "tune"):
        assert name in omnictrl.__all__
        assert callable(getattr(omnictrl, name))
        assert f":func:`{name}`" in (omnictrl.__doc__ or "")
    with pytest.raises(AttributeError, match="no attribute 'montecarlo'"):
        omnictrl.montecarlo  # noqa: B018 (the attribute access is the test)


def test_importing_omnictrl_imports_no_study_until_one_is_used() -> None:
    code = (
        "import sys, omnictrl\n"
        "assert not [m for m in sys.modules if m.startswith('omnictrl.experiments')]\n"
        "omnictrl.monte_carlo\n"
        "assert 'omnictrl.experiments.montecarlo' in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_compare_from_python() -> None:
    result = omnictrl.compare("paper", ["blf-dsc", "computed-torque"], overrides=SHORT)
    assert isinstance(result, ComparisonResult)
    assert result.names == ["blf-dsc", "computed-torque"]
    assert result.plant == RIGID_BODY
    assert [r.status for r in result.runs] == ["held", "held"]
    assert list(result.to_frame()["controller"]) == ["blf-dsc", "computed-torque"]


def test_monte_carlo_from_python_takes_variation_texts() -> None:
    study = omnictrl.monte_carlo("paper", ["plant.m=10%"], samples=3, seed=2, overrides=SHORT)
    assert isinstance(study, StudyResult)
    assert study.variations == (Variation("plant.m", "uniform", (0.1,), True),)
    assert study.n == 3 and study.counts()["held"] == 3
    again = omnictrl.monte_carlo(
        "paper", [Variation("plant.m", "uniform", (0.1,), True)], samples=3, seed=2,
        overrides=SHORT, executor=ThreadExecutor(1),
    )  # fmt: skip
    assert again.samples()["plant.m"].tolist() == study.samples()["plant.m"].tolist()
    assert "--vary plant.m=uniform:10%" in monte_carlo_markdown(study)


def test_sweep_from_python_takes_texts_axes_or_a_mapping() -> None:
    by_text = omnictrl.sweep("paper", ["controller.k1=[0.5, 1.0]"], overrides=SHORT)
    by_map = omnictrl.sweep("paper", {"controller.k1": [0.5, 1.0]}, overrides=SHORT)
    by_axis = omnictrl.sweep("paper", [GridAxis("controller.k1", (0.5, 1.0))], overrides=SHORT)
    assert isinstance(by_text, SweepResult)
    for result in (by_text, by_map, by_axis):
        assert result.axes == (GridAxis("controller.k1", (0.5, 1.0)),)
        assert list(result.table()["controller.k1"]) == [0.5, 1.0]
    assert (
        by_text.table()["rms_error_last_x"].tolist() == by_map.table()["rms_error_last_x"].tolist()
    )
    assert "controller.k1" in sweep_markdown(by_text)
    with pytest.raises(ConfigError) as info:
        omnictrl.sweep("paper", {"k1": [1.0]}, overrides=SHORT)
    assert info.value.field == "grid"
    with pytest.raises(ConfigError) as info:
        omnictrl.sweep("paper", {"controller.k1": []}, overrides=SHORT)
    assert info.value.field == "grid"


def test_faults_from_python() -> None:
    study = omnictrl.faults(
        "paper", {"delay": (5,)}, controllers=["blf-dsc"], samples=1, start=0.5, overrides=SHORT
    )
    assert isinstance(study, FaultStudy)
    assert list(study.cells()["fault"]) == ["none", "delay"]
    assert study.plant == RIGID_BODY and study.definition()["plant"] == "ideal"
    assert "--plant ideal" in study.command()
    assert "on the ideal plant" in faults_markdown(study)


def test_the_faults_page_has_a_row_per_fault_and_size_and_a_column_per_controller() -> None:
    study = omnictrl.faults(
        "paper",
        {"delay": (5, 10)},
        controllers=["blf-dsc", "quadratic"],
        samples=1,
        start=0.5,
        overrides=SHORT,
    )
    text = faults_markdown(study)
    table = [line for line in text.splitlines() if line.startswith("| ")]
    assert table[0].split("|")[1:-1] == [" fault ", " size ", " blf-dsc ", " quadratic "]
    rows = [line.split("|")[1:3] for line in table[1:]]
    assert [(f.strip(), s.strip()) for f, s in rows] == [
        ("none", "—"),
        ("delay", "5 periods"),
        ("delay", "10 periods"),
    ]
    cells = study.cells()
    held = cells[(cells["fault"] == "delay") & (cells["controller"] == "quadratic")]["hold_rate"]
    assert table[-1].split("|")[4].strip().startswith(f"{100 * held.iloc[-1]:.0f} % · ")


# --------------------------------------------------------------------------
# plants
# --------------------------------------------------------------------------


def test_the_command_line_names_each_plant_by_its_own_name() -> None:
    for name in PLANTS:
        plant = plant_named(name)
        assert isinstance(plant, Plant) and plant.name == name
    assert isinstance(plant_named("ideal"), RigidBodyPlant)
    assert isinstance(plant_named("mujoco"), MujocoPlant)
    with pytest.raises(ConfigError) as info:
        plant_named("gazebo")
    assert info.value.field == "plant"


def test_each_plant_takes_its_own_faults() -> None:
    assert RIGID_BODY.faults == {n for n, k in FAULT_KINDS.items() if not k.mujoco}
    assert "slip" not in RIGID_BODY.faults and "wheel" in RIGID_BODY.faults
    assert MujocoPlant().faults == set(LOOP_FAULTS) == {"wheel", "slip"}
    with pytest.raises(ConfigError, match="acts on the MuJoCo plant only") as info:
        RIGID_BODY.check_fault("slip")
    assert info.value.field == "faults"
    with pytest.raises(ConfigError, match="takes the wheel and slip faults only"):
        MujocoPlant().check_fault("delay")


def test_a_plant_is_an_object_not_a_name() -> None:
    assert as_plant(None) is RIGID_BODY
    for bad in ("mujoco", "ideal", 3):
        with pytest.raises(ConfigError) as info:
            as_plant(bad)  # type: ignore[arg-type]
        assert info.value.field == "plant" and "Plant object" in str(info.value)
    with pytest.raises(ConfigError) as info:
        omnictrl.compare("paper", ["blf-dsc"], overrides=SHORT, plant="mujoco")  # type: ignore[arg-type]
    assert info.value.field == "plant"


def test_plants_travel_to_workers_and_compare_equal() -> None:
    for plant in (RIGID_BODY, MujocoPlant(), MujocoPlant(settle_time=0.1)):
        assert pickle.loads(pickle.dumps(plant)) == plant
    assert MujocoPlant() != MujocoPlant(settle_time=0.1)


class _Recording(Plant):
    """A plant of a user's own: the rigid-body run, counted."""

    name = "recording"
    description = "a recording plant"
    faults = frozenset({"delay"})
    runs: ClassVar[list[str]] = []

    def run(self, scenario, *, repeat=1):  # type: ignore[no-untyped-def]
        self.runs.append(scenario.name)
        return RIGID_BODY.run(scenario, repeat=repeat)


def test_a_plant_of_ones_own_closes_the_loops_of_a_study() -> None:
    plant = _Recording()
    _Recording.runs.clear()
    scenario = load_scenario("paper", overrides=SHORT)
    outcome = evaluate(scenario, plant=plant)
    assert _Recording.runs == ["paper"] and outcome.status == "held"
    assert outcome.metrics == evaluate(scenario, stream=False).metrics
    result = omnictrl.compare("paper", ["blf-dsc"], overrides=SHORT, plant=plant)
    assert _Recording.runs == ["paper", "paper"] and result.plant is plant
    with pytest.raises(ConfigError, match="the recording plant does not take it"):
        omnictrl.faults("paper", ["pulse"], samples=1, plant=plant, overrides=SHORT)


# --------------------------------------------------------------------------
# layers and front door
# --------------------------------------------------------------------------


def test_the_studies_import_neither_the_output_nor_mujoco() -> None:
    code = (
        "import sys\n"
        "import omnictrl.experiments.compare, omnictrl.experiments.faults\n"
        "import omnictrl.experiments.montecarlo, omnictrl.experiments.sweep\n"
        "import omnictrl.experiments.tuning\n"
        "bad = [m for m in sys.modules if m.startswith(('omnictrl.output', 'omnictrl.mujoco'))]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
    root = Path(omnictrl.__file__).parent / "experiments"
    for path in root.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        assert "..output" not in text and "mujoco" not in text.lower(), path


def test_a_sweep_is_written_by_the_output_layer(tmp_path: Path) -> None:
    result = omnictrl.sweep("paper", {"controller.k1": [0.5, 1.0]}, overrides=SHORT)
    write_sweep(result, tmp_path)
    names = {p.name for p in tmp_path.iterdir()}
    assert names == {
        "sweep.csv",
        "sweep.parquet",
        "sweep.md",
        "sweep.json",
        "scenario.toml",
        "sweep.png",
        "report.html",
    }


def test_the_front_door_says_3_to_8_wheels(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "3 to 8 wheels" in text and "three-wheeled" not in text
    first = (omnictrl.__doc__ or "").splitlines()[0]
    assert "3 to 8 wheels" in first and "three-wheeled" not in first
