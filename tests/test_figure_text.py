"""Every figure keeps its text (titles, labels, ticks, legends) inside its canvas (issue 23, item 5).

Each figure of :mod:`pipeline.reporting.figures` (and the robust study's Pareto figure) is drawn from small
arrays of the shapes the stages give it, at the size and dpi the stages save it, and every visible
text artist's extent must lie within the figure.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pipeline.reporting import figures
from zpolicy.policy import ZPolicy

DPI = 120


def _policies():
    rng = np.random.default_rng(0)
    make = lambda: ZPolicy(np.r_[rng.normal(size=2), 0.1 * rng.normal(size=1)], 2)  # noqa: E731
    return {"imitation": [make(), make()], "learned": [make(), make()]}


def _fig3():
    u = np.arange(201)
    frame = {"update": u}
    for name in ("reg", "unreg"):
        for k, v in (("mean", -100 + 0.2 * u), ("std", 10 + 0 * u), ("min", -300 + u), ("ci_low", -110 + 0.2 * u),
                     ("ci_high", -90 + 0.2 * u)):
            frame[f"{name}_{k}"] = v
    return figures.fig3(pd.DataFrame(frame), {"reg": ("regularised eNAC", 20, "tab:blue"),
                                              "unreg": ("unregularised eNAC", 20, "tab:red")}, -49.0, -150.0, 500, 29)


def _curves():
    t = np.linspace(1.0, 0.0, 50)
    return [(name, t, np.sin(3 * t) + i) for i, name in enumerate(figures.FIG4_STYLES)]


def _pareto():
    from pipeline.tools.robust import pareto_figure

    s = {"reward_final_mean": -52.0, "reward_final_ci": [-54.0, -50.0], "roa_fraction_median": 0.5,
         "perturbation_5pct_failure_median": 0.4, "runs": 20}
    refs = {"imitation": {"reward_final": -150.0, "roa_fraction": 0.96, "perturbation_5pct_failure": 0.09},
            "lqr": {"reward_final": -49.0, "roa_fraction": 0.26, "perturbation_5pct_failure": 0.32}}
    return pareto_figure({"paper": {"summary": s}, "certify_alpha0_20": {"summary": dict(s, roa_fraction_median=0.6)}},
                         refs)


FIGURES = {
    "fig3": _fig3,
    "fig4": lambda: figures.fig4(_curves()),
    "fig4_time": lambda: figures.fig4_time(_curves(), 0.05),
    "fig5": lambda: figures.fig5(np.random.default_rng(1).normal(size=(5, 6)), np.zeros(6), np.ones(6), 14),
    "spectral_radius": lambda: figures.spectral_radius_over_updates(
        {"reg": np.full((3, 11), 0.98), "unreg": np.full((3, 11), 1.01)}, {"reg": "regularised", "unreg": "unreg"}),
    "poles": lambda: figures.pole_zero_maps(_policies()),
    "bode": lambda: figures.bode(_policies(), 0.02),
    "roa": lambda: figures.region_of_attraction(
        {n: np.random.default_rng(2).random((41, 41)) > 0.5 for n in
         ("imitation", "reg_best", "reg_median", "reg_worst", "unreg_median", "lqr")},
        np.linspace(-2, 2, 41), np.linspace(-0.6, 0.6, 41), ((-1, 1), (-0.1, 0.1))),
    "pareto": _pareto,
    "learning_curve": lambda: figures.learning_curve(
        np.linspace(800, 936, 46)[None] + np.zeros((2, 1)), np.full((2, 46), 936.0), "inverted_double_pendulum", 20,
        reference=936.0),
}


def outside(fig) -> list[str]:
    """What of ``fig`` leaves the canvas (1 px slack): every title, axis label, legend text and figure text by
    name, and the drawn extent of everything (tick labels included) as a whole."""
    fig.set_dpi(DPI)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    w, h = fig.canvas.get_width_height()

    def off(box) -> bool:
        return box.x0 < -1 or box.y0 < -1 or box.x1 > w + 1 or box.y1 > h + 1

    texts = list(fig.texts)
    for ax in fig.axes:
        texts += [ax.title, ax._left_title, ax._right_title, ax.xaxis.label, ax.yaxis.label]
        legend = ax.get_legend()
        if legend is not None:
            texts += list(legend.get_texts())
    out = []
    for text in texts:
        if text.get_visible() and text.get_text().strip() and off(text.get_window_extent(renderer)):
            box = text.get_window_extent(renderer)
            out.append(f"{text.get_text()[:60]!r} at x {box.x0:.0f}..{box.x1:.0f}, y {box.y0:.0f}..{box.y1:.0f} "
                       f"(canvas {w} x {h})")
    drawn = fig.get_tightbbox(renderer).transformed(fig.dpi_scale_trans)
    if not out and off(drawn):
        out.append(f"the drawn extent x {drawn.x0:.0f}..{drawn.x1:.0f}, y {drawn.y0:.0f}..{drawn.y1:.0f} "
                   f"(canvas {w} x {h}): a tick label or legend outside")
    return out


@pytest.mark.parametrize("name", FIGURES)
@pytest.mark.slow
def test_every_text_of_the_figure_is_inside_its_canvas(name):
    fig = FIGURES[name]()
    try:
        assert outside(fig) == [], f"{name}: text outside the canvas"
    finally:
        figures.close(fig)


def test_the_check_sees_a_title_that_runs_off():
    plt = figures.pyplot()
    fig, ax = plt.subplots(figsize=(3, 2))
    ax.set_title("a title far too long for a figure three inches wide, so it runs off both sides")
    try:
        assert outside(fig)
    finally:
        plt.close(fig)
