"""Figures, claims and the HTML report on a synthetic, analytic result."""

from __future__ import annotations

import base64
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.figure import Figure
from numpy.typing import NDArray
from omnictrl.analysis import metrics
from omnictrl.output import figures as plots
from omnictrl.output import report

AXES = ("x", "y", "theta")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@dataclass(frozen=True)
class FakeResult:
    """Minimal object satisfying ``metrics.ResultLike``."""

    columns: dict[str, NDArray[np.float64]]
    params: Mapping[str, Any]
    name: str = "synthetic"
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def t(self) -> NDArray[np.float64]:
        return self.columns["t"]

    def __getitem__(self, name: str) -> NDArray[np.float64]:
        return self.columns[name]

    def vec(self, prefix: str) -> NDArray[np.float64]:
        return np.column_stack([self.columns[f"{prefix}_{a}"] for a in AXES])


def make_result(
    *,
    duration: float = 60.0,
    dt: float = 0.02,
    tau_limit: float = 300.0,
    e1_spike: float = 0.0,
    name: str = "synthetic",
) -> FakeResult:
    """A smooth closed-loop-like run built from analytic signals.

    ``tau_limit`` clips a 2 N·m torque (saturation when < 2); ``e1_spike``
    adds a bump of that height to ``e1_x`` around t = 20 s (a violation
    when it exceeds ``b1 = 0.5``).
    """
    t = np.arange(round(duration / dt) + 1) * dt
    amp = np.array([1.5, 1.0, 1.0])
    om = np.array([0.1, 0.2, 0.1])
    e0 = np.array([0.4, -0.4, 0.3])
    decay = np.exp(-t)[:, None]
    qr = amp * np.sin(om * t[:, None])
    qr_dot = amp * om * np.cos(om * t[:, None])
    q = qr + e0 * decay
    q_dot = qr_dot - 0.8 * e0 * decay  # not q's derivative: keeps |V - V_r| inside b2
    beta1 = 0.05 * (np.exp(-0.5 * t) - np.exp(-5.0 * t))[:, None] * np.ones(3)
    e1 = q - qr - beta1
    e1[:, 0] += e1_spike * np.exp(-(((t - 20.0) / 0.5) ** 2))

    def body(world: NDArray[np.float64]) -> NDArray[np.float64]:
        c, s = np.cos(q[:, 2]), np.sin(q[:, 2])
        return np.column_stack(
            [
                c * world[:, 0] + s * world[:, 1],
                -s * world[:, 0] + c * world[:, 1],
                world[:, 2],
            ]
        )

    v = body(q_dot)
    vr = body(qr_dot)
    alpha = vr - 0.5 * e1
    alpha_dot = np.gradient(alpha, t, axis=0) + 0.01 * np.sin(7.0 * t)[:, None]
    beta2 = np.zeros_like(v)
    e2 = v - alpha - beta2
    phases = np.array([0.0, 2.0, 4.0])
    tau_cmd = 2.0 * np.sin(0.5 * t[:, None] + phases)
    tau = np.clip(tau_cmd, -tau_limit, tau_limit)
    sat = (tau != tau_cmd).astype(float)
    b = np.full(3, 0.5)
    margin1 = b - np.abs(e1)
    margin2 = b - np.abs(e2)
    ok = ((margin1 > 0).all(axis=1) & (margin2 > 0).all(axis=1)).astype(float)

    cols: dict[str, NDArray[np.float64]] = {"t": t}
    for i, key in enumerate(("x", "y", "theta")):
        cols[key] = q[:, i]
        cols[f"{key}_ref"] = qr[:, i]
        cols[f"d{key}_ref"] = qr_dot[:, i]
    for i, key in enumerate(("vx", "vy", "omega")):
        cols[key] = v[:, i]
    vectors = {
        "vr": vr,
        "e1": e1,
        "e2": e2,
        "alpha": alpha,
        "alpha_dot": alpha_dot,
        "lambda1": e1,
        "lambda2": e2,
        "nn": 0.0 * e1,
        "beta1": beta1,
        "beta2": beta2,
        "margin1": margin1,
        "margin2": margin2,
        "d": 0.01 * np.sin(np.array([1.0, 2.0, 3.0]) * t[:, None]),
    }
    for prefix, arr in vectors.items():
        for i, a in enumerate(AXES):
            cols[f"{prefix}_{a}"] = arr[:, i]
    for w in range(3):
        cols[f"tau_cmd_{w + 1}"] = tau_cmd[:, w]
        cols[f"tau_{w + 1}"] = tau[:, w]
        cols[f"sat_{w + 1}"] = sat[:, w]
    cols["constraint_ok"] = ok
    cols["input_ok"] = np.ones_like(t)
    params = {
        "controller": {
            "b1": [0.5, 0.5, 0.5],
            "b2": [0.5, 0.5, 0.5],
            "k1": [0.5, 0.5, 0.5],
            "tau_min": [-tau_limit] * 3,
            "tau_max": [tau_limit] * 3,
            "compensation": "eq7",
        },
        "sim": {"duration": duration, "dt": dt, "substeps": 1},
        "note": "<b>not markup</b> & friends",
    }
    return FakeResult(columns=cols, params=params, name=name)


@pytest.fixture(scope="module")
def good() -> FakeResult:
    return make_result()


@pytest.fixture(scope="module")
def tight() -> FakeResult:
    return make_result(tau_limit=1.0, name="tight")


@pytest.fixture(scope="module")
def violating() -> FakeResult:
    return make_result(e1_spike=0.8, name="violating")


# ----------------------------------------------------------------------------
# figures
# ----------------------------------------------------------------------------


@pytest.mark.parametrize("stem", list(plots.FIGURES))
def test_each_figure_renders(good: FakeResult, stem: str) -> None:
    fig = plots.FIGURES[stem](good)
    assert isinstance(fig, Figure)
    fig.canvas.draw()
    assert len(fig.axes) >= 1
    title = fig.get_suptitle()
    assert "synthetic" in title
    for ax in fig.axes:
        assert ax.get_ylabel()
        assert ax.get_legend() is not None


def test_figures_do_not_touch_pyplot(good: FakeResult) -> None:
    import matplotlib.pyplot as plt

    before = plt.get_fignums()
    for make in plots.FIGURES.values():
        make(good)
    assert plt.get_fignums() == before


def test_fig5_draws_bounds(good: FakeResult) -> None:
    fig = plots.fig5_errors(good)
    assert len(fig.axes) == 6
    for ax in fig.axes:
        levels = {
            round(float(line.get_ydata()[0]), 9)
            for line in ax.get_lines()
            if len(set(np.asarray(line.get_ydata(), dtype=float))) == 1
        }
        assert {0.5, -0.5} <= levels
        lo, hi = ax.get_ylim()
        assert lo < -0.5 and hi > 0.5


def test_fig5_marks_violations(violating: FakeResult) -> None:
    fig = plots.fig5_errors(violating)
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert "constraint violated" in labels
    assert fig.axes[0].get_yscale() == "linear"  # 0.8 vs 0.5: no need for a log axis
    huge = make_result(e1_spike=50.0, name="huge")
    fig = plots.fig5_errors(huge)
    assert fig.axes[0].get_yscale() == "symlog"  # row x, e1 panel
    assert fig.axes[2].get_yscale() == "linear"  # row y, e1 panel
    assert "symlog" in fig.axes[0].get_ylabel()
    fig.canvas.draw()


def test_fig7_limits_drawn_only_when_near(good: FakeResult, tight: FakeResult) -> None:
    def limit_levels(res: FakeResult) -> set[float]:
        fig = plots.fig7_torque(res)
        return {
            round(float(line.get_ydata()[0]), 9)
            for ax in fig.axes
            for line in ax.get_lines()
            if len(set(np.asarray(line.get_ydata(), dtype=float))) == 1
        }

    assert limit_levels(tight) == {1.0, -1.0}
    labels = plots.fig7_torque(tight).axes[0].get_legend_handles_labels()[1]
    assert any(label.startswith("saturated (") for label in labels)
    assert limit_levels(good) == set()  # 300 N·m is far beyond 3 x 2 N·m


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory, violating: FakeResult) -> dict[str, Path]:
    """The six figures of the violating run, written once for the module."""
    return plots.save_all(violating, tmp_path_factory.mktemp("figs") / "out", dpi=50)


def test_save_all_writes_six_pngs(saved: dict[str, Path]) -> None:
    out = saved
    assert list(out) == [
        "fig2_path",
        "fig3_pose",
        "fig4_velocity",
        "fig5_errors",
        "fig6_surface",
        "fig7_torque",
    ]
    for stem, path in out.items():
        assert path.name == f"{stem}.png"
        assert path.parent.name == "out"  # created by save_all
        data = path.read_bytes()
        assert data.startswith(PNG_MAGIC)
        assert len(data) > 1000


# ----------------------------------------------------------------------------
# claims
# ----------------------------------------------------------------------------


def claims_by_name(res: FakeResult, **kwargs: Any) -> dict[str, report.Claim]:
    claims = report.check_claims(res, metrics.compute(res), **kwargs)
    return {c.name: c for c in claims}


def test_claims_pass_on_good_run(good: FakeResult) -> None:
    claims = claims_by_name(good)
    assert set(claims) == {
        "e1_bound",
        "e2_bound",
        "q_bound",
        "v_bound",
        "torque_limits",
        "settling",
    }
    assert all(c.passed for c in claims.values()), claims
    assert "0.4" in claims["e1_bound"].detail  # the measured peak |e1_x|


def test_claims_fail_on_bound_violation(violating: FakeResult) -> None:
    claims = claims_by_name(violating)
    assert not claims["e1_bound"].passed
    assert "x" in claims["e1_bound"].detail
    # the bump exp(-((t - 20) / 0.5)^2) * 0.8 first exceeds 0.5 at t = 19.66 s
    match = re.search(r"first crossing at t = ([0-9.]+) s", claims["e1_bound"].detail)
    assert match is not None
    assert float(match.group(1)) == pytest.approx(19.66, abs=0.02)
    assert claims["e2_bound"].passed
    assert claims["torque_limits"].passed


def test_claims_torque_limit_violation(good: FakeResult) -> None:
    cols = dict(good.columns)
    cols["tau_2"] = cols["tau_2"].copy()
    cols["tau_2"][10] = 301.0
    bad = FakeResult(columns=cols, params=good.params, name="bad torque")
    claims = claims_by_name(bad)
    assert not claims["torque_limits"].passed
    assert "301" in claims["torque_limits"].detail
    low = dict(good.columns)
    low["tau_3"] = low["tau_3"].copy()
    low["tau_3"][5] = -300.5
    claims = claims_by_name(FakeResult(columns=low, params=good.params))
    assert not claims["torque_limits"].passed


def test_settling_threshold_keyword(good: FakeResult) -> None:
    # The synthetic error decays as exp(-t): tiny after 50 s.
    assert claims_by_name(good)["settling"].passed
    assert not claims_by_name(good, settle_tol=0.0)["settling"].passed
    cols = dict(good.columns)
    cols["x"] = cols["x"] + 0.1  # a constant 0.1 m offset never settles
    claims = claims_by_name(FakeResult(columns=cols, params=good.params))
    assert not claims["settling"].passed
    assert claims_by_name(FakeResult(columns=cols, params=good.params), settle_tol=0.2)[
        "settling"
    ].passed


# ----------------------------------------------------------------------------
# HTML report
# ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def html_text(
    tmp_path_factory: pytest.TempPathFactory, violating: FakeResult, saved: dict[str, Path]
) -> str:
    m = metrics.compute(violating)
    path = tmp_path_factory.mktemp("report") / "out" / "report.html"
    report.write_html(violating, m, saved, path, title="Run <one> & two")
    return path.read_text(encoding="utf-8")


def test_html_is_self_contained(html_text: str) -> None:
    # no address, stylesheet or script outside the pictures' data (whose
    # base64 may spell anything: "...qcHTTPuk..." with matplotlib 3.7)
    text = re.sub(r"data:image/png;base64,[A-Za-z0-9+/=]+", "", html_text).lower()
    assert "http" not in text
    assert "<link" not in text
    assert "<script" not in text
    srcs = re.findall(r'src="([^"]*)"', html_text)
    assert len(srcs) == 6
    for src in srcs:
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1]).startswith(PNG_MAGIC)


def test_html_contents(html_text: str) -> None:
    assert html_text.startswith("<!DOCTYPE html>")
    assert "<style>" in html_text
    # title and parameter values are escaped
    assert "Run &lt;one&gt; &amp; two" in html_text
    assert "&lt;b&gt;not markup&lt;/b&gt; &amp; friends" in html_text
    assert "<b>not markup</b>" not in html_text
    # metrics with units, claims with pass/fail classes, parameters
    for name in metrics.METRIC_DOCS:
        assert name in html_text
    assert "N·m" in html_text
    assert 'class="fail"' in html_text
    assert 'class="pass"' in html_text
    assert "controller.b1" in html_text
    assert "q - q_r" in html_text or "q − q_r" in html_text


def test_html_default_title(good: FakeResult, tmp_path: Path) -> None:
    path = tmp_path / "r.html"
    report.write_html(good, metrics.compute(good), {}, path)
    text = path.read_text(encoding="utf-8")
    assert "<title>" in text and "synthetic" in text
    assert "<img" not in text
