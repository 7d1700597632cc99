"""``decloco plot``: every figure is written as a non-blank PNG and a PDF, from fake run directories."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pytest

from test_reporting import make_run

PER_RUN = ("fig6_kinetics", "fig7a_per_body", "fig7b_train_test", "displacement_per_body")


@pytest.fixture(scope="module")
def plotted(tmp_path_factory):
    """Two runs (DecLoco and SCN-0) plotted once; every test reads the figures."""
    from decloco.cli import main

    root = tmp_path_factory.mktemp("plots")
    runs = [make_run(root / "a", controller="decloco", generations=8, seconds=0.1),
            make_run(root / "b", controller="scn0", generations=6, seconds=0.1, seed=1)]
    out = root / "figures"
    try:
        main(["plot", *map(str, runs), "--out", str(out), "--repeats", "2", "--threads", "2",
              "--bodies", "train,test,park"])
    except SystemExit as exit_:
        assert not exit_.code
    return out


def _assert_not_blank(path):
    image = iio.imread(path)
    assert image.ndim == 3 and image.shape[0] > 200 and image.shape[1] > 200
    colours = image[..., :3].astype(np.int64) @ np.array([1 << 16, 1 << 8, 1])
    background = (colours == colours.flat[0]).mean()
    assert background < 0.95, f"{path} is {background:.0%} one colour"
    assert len(np.unique(colours)) > 20


@pytest.mark.parametrize("name", PER_RUN)
@pytest.mark.parametrize("run", ["a", "b"])
def test_each_run_gets_every_figure_as_a_non_blank_png_and_a_pdf(plotted, run, name):
    _assert_not_blank(plotted / run / f"{name}.png")
    assert (plotted / run / f"{name}.pdf").read_bytes().startswith(b"%PDF")


def test_the_ablation_figure_puts_all_runs_on_one_axis(plotted):
    _assert_not_blank(plotted / "fig8_ablation.png")
    assert (plotted / "fig8_ablation.pdf").read_bytes().startswith(b"%PDF")


def test_the_displacement_chart_covers_all_22_bodies(tmp_path):
    from decloco.controllers import make_controller
    from decloco.reporting.evaluation import evaluate_solutions, select_bodies
    from decloco.reporting.figures import displacement_figure
    from decloco.simulation import SimulationConfig

    controller = make_controller("decloco")
    report = evaluate_solutions(controller, np.zeros(controller.num_params), select_bodies("all"),
                                simulation=SimulationConfig(seconds=0.05), threads=2)
    figure = displacement_figure(report, "all bodies")
    labels = [label.get_text() for label in figure.axes[0].get_xticklabels()]
    assert len(labels) == 22 and "park" in labels and "babya" in labels


def test_figures_are_labelled(plotted):
    from decloco.reporting import figures
    from decloco.reporting.runs import load_run

    run = load_run(plotted.parent / "a")
    axes = figures.kinetics_figure(run.generations, "t").axes[0]
    assert axes.get_xlabel() == "generation" and "fitness" in axes.get_ylabel()
    assert axes.get_legend() is not None
    axes = figures.ablation_figure([("decloco", "decloco", run.generations)]).axes[0]
    assert axes.get_yscale() == "symlog" and axes.get_legend() is not None


def test_learning_curves_show_the_centres_perturbed_fitness_where_the_run_measured_it(plotted):
    from decloco.reporting import figures
    from decloco.reporting.runs import load_run

    generations = dict(load_run(plotted.parent / "a").generations)
    generations.pop("center_fitness", None)
    labels = lambda figure: [line.get_label() for line in figure.axes[0].get_lines()]  # noqa: E731
    assert not any("centre" in label for label in labels(figures.kinetics_figure(generations, "t")))
    centre = np.full(len(generations["generation"]), np.nan)
    centre[1::2] = 0.25
    generations["center_fitness"] = centre
    kinetics = figures.kinetics_figure(generations, "t")
    (line,) = [line for line in kinetics.axes[0].get_lines() if line.get_label() == "centre, perturbed episodes"]
    assert np.array_equal(line.get_xdata(), generations["generation"][1::2]) and set(line.get_ydata()) == {0.25}
    figure = figures.ablation_figure([("r", "decloco", generations)])
    assert "_r: centre, perturbed" in labels(figure) and "_r: best so far" not in labels(figure)
    legend = [text.get_text() for text in figure.axes[0].get_legend().get_texts()]
    assert legend == ["r", "(solid) median", "(dotted) centre, perturbed"]  # each run once, each style once


def test_the_ablation_legend_of_many_runs_stands_beside_the_axes(plotted):
    from decloco.reporting import figures
    from decloco.reporting.runs import load_run

    generations = load_run(plotted.parent / "a").generations
    figure = figures.ablation_figure([(f"run {index}", "decloco", generations) for index in range(6)])
    figure.canvas.draw()
    legend, axes = figure.axes[0].get_legend().get_window_extent(), figure.axes[0].get_window_extent()
    assert legend.x0 >= axes.x1 and len(figure.axes[0].get_legend().get_texts()) == 6 + 2


def test_the_transfer_figure_gives_each_model_its_own_colour_and_its_share_curve():
    from decloco.reporting import figures

    models = {"decloco": ("decloco", [0.0, 0.2, 0.4, 0.1]), "decloco-pool": ("decloco", [0.3, 0.2, 0.5, -0.1]),
              "mlp4": ("mlp4", [0.0, 0.0, 0.05, 0.1])}
    figure = figures.transfer_histogram(models, "generated:4:9")
    counts, shares = figure.axes
    lines = shares.get_lines()[:3]
    assert [line.get_label() for line in lines] == ["decloco: median +0.15 m", "decloco-pool: median +0.25 m",
                                                    "mlp4: median +0.03 m"]
    assert len({line.get_color() for line in lines}) == 3
    # Each body's dx with the share of bodies reaching at least it, held back to the previous dx.
    assert list(zip(lines[1].get_xdata(), lines[1].get_ydata())) == [(-0.1, 1.0), (0.2, 0.75), (0.3, 0.5), (0.5, 0.25)]
    assert lines[1].get_drawstyle() == "steps-pre"
    assert len(counts.patches) == 3 and "4 per model" in counts.get_title()


def test_the_generation_axes_have_whole_numbered_ticks():
    """Generations are whole numbers: Figure 6 and 8 never tick 2.5, 7.5, ..."""
    from decloco.reporting.figures import ablation_figure, kinetics_figure

    x = np.arange(1, 21)
    generations = {"generation": x, "best": x * 0.1, "median": x * 0.05, "mean": x * 0.05, "worst": -x * 0.1,
                   "best_ever": x * 0.1}
    for figure in (kinetics_figure(generations, "t"), ablation_figure([("decloco", "a", generations)])):
        ticks = figure.axes[0].get_xticks()
        assert len(ticks) > 2 and np.all(ticks == np.round(ticks)), ticks
