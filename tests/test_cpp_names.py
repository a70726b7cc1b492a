"""The C++ wrapper's parameter names are generated from the scenario schema and the C header."""

from __future__ import annotations

import re
from pathlib import Path

from omnictrl.cli import cpp_names
from omnictrl.scenario import ControllerParams, PlantParams

ROOT = Path(__file__).resolve().parents[1]


def test_parameter_names_hpp_is_generated_from_the_schema() -> None:
    committed = (ROOT / cpp_names.HEADER_PATH).read_text(encoding="utf-8")
    c_header = (ROOT / cpp_names.C_HEADER).read_text(encoding="utf-8")
    assert committed == cpp_names.render(c_header), "run: python -m omnictrl.cli.cpp_names"
    assert cpp_names.main(["--check", "--root", str(ROOT)]) == 0


def test_the_cpp_names_are_the_scenario_files() -> None:
    text = (ROOT / cpp_names.HEADER_PATH).read_text(encoding="utf-8")
    model, controller = (
        re.findall(r"^  X\((\w+), (\w+)\)", part, re.M) for part in text.split("#define ")[2:4]
    )
    assert [k for k, _ in model] == list(PlantParams.model_fields)
    assert {k for k, _ in controller} <= set(ControllerParams.model_fields)
    assert ("rbf_centre_range", "range") in controller and ("cross_term", "choice") in controller
    assert 'cross_term[] = {"nonsingular", "paper"};' in text
    for name in ("robot.position_x", "robot.drive_angle_deg", "faults.wheel_effectiveness"):
        assert f'{name.replace(".", "_")}[] = "{name}";' in text


def test_the_lists_carry_the_schemas_comments() -> None:
    text = (ROOT / cpp_names.HEADER_PATH).read_text(encoding="utf-8")
    assert "  /* robot mass [kg]; > 0 */ \\\n  X(m, number) \\\n" in text
    assert "/* [lo, hi] of the uniform centres [m/s, m/s, rad/s]; lo < hi, finite */" in text
    assert all(len(line) <= 100 for line in text.splitlines())


def _body(text: str, struct: str) -> str:
    start = text.index(f"struct {struct} {{")
    return text[start : text.index("\n};", start)]


def test_the_cpp_fields_are_declared_from_the_lists() -> None:
    """No key of the lists is a hand-written field of Model or Parameters."""
    text = (ROOT / cpp_names.HEADER_PATH).read_text(encoding="utf-8")
    hpp = (ROOT / cpp_names.HEADER_PATH).with_name("controller.hpp").read_text(encoding="utf-8")
    for struct, macro in (("Model", "MODEL"), ("Parameters", "CONTROLLER")):
        body = _body(hpp, struct)
        assert f"OMNICTRL_{macro}_PARAMETERS(OMNICTRL_FIELD)" in body
        part = text[text.index(f"#define OMNICTRL_{macro}_PARAMETERS") :]
        keys = re.findall(r"^  X\((\w+), \w+\)", part.split("\n\n")[0], re.M)
        assert keys
        for key in keys:
            assert not re.search(rf"^ +[\w:<>, ]+ {key} *(=|\{{|;)", body, re.M), (struct, key)


def test_a_key_the_c_struct_lacks_is_left_out(tmp_path: Path) -> None:
    c_header = (ROOT / cpp_names.C_HEADER).read_text(encoding="utf-8")
    fewer = c_header.replace("    double rbf_centre_range[2];\n", "")
    assert fewer != c_header
    assert "X(rbf_centre_range" not in cpp_names.render(fewer)
    for path in (cpp_names.C_HEADER, cpp_names.HEADER_PATH):
        (tmp_path / path).parent.mkdir(parents=True, exist_ok=True)
    (tmp_path / cpp_names.C_HEADER).write_text(fewer, encoding="utf-8")
    assert cpp_names.main(["--check", "--root", str(tmp_path)]) == 1  # none written yet
    assert cpp_names.main(["--root", str(tmp_path)]) == 0
    assert cpp_names.main(["--check", "--root", str(tmp_path)]) == 0
    (tmp_path / cpp_names.C_HEADER).write_text(c_header, encoding="utf-8")
    assert cpp_names.main(["--check", "--root", str(tmp_path)]) == 1  # stale
