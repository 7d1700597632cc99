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


def test_the_ablation_figure_draws_each_controller_once_over_its_runs(plotted):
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
    figure = figures.ablation_figure([("budget", [figures.Series("decloco", "decloco", [run.generations])])])
    assert figure.axes[0].get_yscale() == "symlog" and figure.legends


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


def _curves(seeds: int, generations: int, offset: float = 0.0, seed: int = 0) -> list[dict]:
    rng = np.random.default_rng(seed)
    x = np.arange(1, generations + 1)
    return [{"generation": x, "median": offset + 0.05 * x + rng.normal(0, 0.1, generations)} for _ in range(seeds)]


def _legend_clear_of_every_axes(figure) -> None:
    """The legend's box overlaps no axes' data area (matplotlib gives both boxes once drawn)."""
    figure.canvas.draw()
    legends = figure.legends + [axes.get_legend() for axes in figure.axes if axes.get_legend() is not None]
    assert legends
    for legend in legends:
        box = legend.get_window_extent()
        for axes in figure.axes:
            assert not box.overlaps(axes.get_window_extent()), (legend, axes.get_title())


def _line_colours(figure, linewidth: float) -> list[str]:
    from matplotlib.colors import to_hex

    return [to_hex(line.get_color()) for axes in figure.axes for line in axes.get_lines()
            if line.get_linewidth() == linewidth]


def test_figure_8_puts_each_budget_in_its_own_panel_seeds_thin_and_their_iqm_bold():
    from scipy.stats import trim_mean

    from decloco.controllers import CONTROLLERS
    from decloco.reporting import figures

    decloco, scn0, mlp4 = _curves(3, 20), _curves(3, 20, offset=-1.0, seed=1), _curves(2, 20, seed=2)
    paper = _curves(1, 40, offset=-50.0, seed=3)
    panels = figures.budget_panels([((32, 20), figures.Series("decloco", "decloco", decloco)),
                                    ((32, 40), figures.Series("decloco-paper", "decloco", paper)),
                                    ((32, 20), figures.Series("scn0", "scn0", scn0)),
                                    ((32, 20), figures.Series("mlp4", "mlp4", mlp4))])
    assert [title for title, _ in panels] == ["population 32, 20 generations", "population 32, 40 generations"]
    figure = figures.ablation_figure(panels)
    study, budget = figure.axes
    assert study.get_yscale() == budget.get_yscale() == "symlog"
    assert len(study.get_lines()) == 3 + 3 + 2 + 3 and len(budget.get_lines()) == 1 + 1  # thin seeds, bold IQMs
    bold = [line for line in study.get_lines() if line.get_linewidth() > 2]
    assert bold[0].get_ydata() == pytest.approx(trim_mean([c["median"] for c in decloco], 0.25, axis=0))
    assert len(study.collections) == 3 and not budget.collections  # a band per series of two or more seeds
    band = study.collections[0].get_paths()[0].vertices[:, 1]
    seeds = np.array([c["median"] for c in decloco])
    assert band.min() >= seeds.min() - 1e-9 and band.max() <= seeds.max() + 1e-9  # inside the seeds' range
    colours = _line_colours(figure, 2.2)
    assert len(colours) == len(set(colours)) == 4  # decloco-paper is not decloco's colour
    assert colours[:3] == [CONTROLLERS[kind].colour.lower() for kind in ("decloco", "scn0", "mlp4")]
    _legend_clear_of_every_axes(figure)
    texts = [text.get_text() for text in figure.legends[0].get_texts()]
    assert texts[:4] == ["decloco (3 seeds)", "scn0 (3 seeds)", "mlp4 (2 seeds)", "decloco-paper (1 seed)"]


def test_series_colours_never_repeat_in_a_figure():
    from decloco.controllers import CONTROLLERS
    from decloco.reporting.figures import series_colours

    kinds = ["decloco"] * 5 + ["global"] * 4 + ["unregistered"] * 8 + list(CONTROLLERS)
    colours = series_colours(kinds)
    assert len(set(colours)) == len(colours) == len(kinds)
    assert colours[0] == CONTROLLERS["decloco"].colour.lower() and colours[5] == CONTROLLERS["global"].colour.lower()


def test_the_transfer_figure_has_a_profile_panel_per_pool_and_a_box_plot_sorted_by_median():
    from decloco.reporting import figures
    from decloco.reporting.statistics import performance_profile

    rng = np.random.default_rng(0)
    four = {"decloco": ("decloco", rng.normal(0.0, 0.2, (3, 30))), "wave-four": ("wave", rng.normal(0.2, 0.2, (1, 30))),
            "decloco-implicitfast": ("decloco", rng.normal(0.1, 0.2, (2, 30)))}
    generated = {"decloco-generated": ("decloco", rng.normal(-0.1, 0.2, (2, 30))),
                 "scn0-generated": ("scn0", rng.normal(0.05, 0.2, (2, 30)))}
    figure = figures.transfer_figure({"babya, insect, spider, ant (4)": four, "generated:200:1 (200)": generated},
                                     "generated:30:9")
    *profiles, box = figure.axes
    assert [axes.get_title() for axes in profiles] == ["trained on babya, insect, spider, ant (4)",
                                                       "trained on generated:200:1 (200)"]
    first = profiles[0].get_lines()[0]
    share = performance_profile(four["decloco"][1], first.get_xdata()).share
    assert first.get_ydata() == pytest.approx(share) and first.get_label() == "decloco"
    assert len(profiles[0].collections) == 3  # a band for every group, one seed included (it resamples bodies)
    scores = {**four, **generated}
    order = sorted(scores, key=lambda name: np.median(scores[name][1]))
    assert [label.get_text().split(" (")[0] for label in box.get_yticklabels()] == order
    colours = _line_colours(figure, 1.8)
    assert len(colours) == len(set(colours)) == 5
    _legend_clear_of_every_axes(figure)


def test_the_generation_axes_have_whole_numbered_ticks():
    """Generations are whole numbers: Figure 6 and 8 never tick 2.5, 7.5, ..."""
    from decloco.reporting import figures

    x = np.arange(1, 21)
    generations = {"generation": x, "best": x * 0.1, "median": x * 0.05, "mean": x * 0.05, "worst": -x * 0.1,
                   "best_ever": x * 0.1}
    for figure in (figures.kinetics_figure(generations, "t"),
                   figures.ablation_figure([("b", [figures.Series("decloco", "decloco", [generations])])])):
        ticks = figure.axes[0].get_xticks()
        assert len(ticks) > 2 and np.all(ticks == np.round(ticks)), ticks


def test_a_symlog_fitness_axis_labels_more_than_the_powers_of_ten():
    from decloco.reporting import figures

    x = np.arange(1, 11)
    figure = figures.ablation_figure([("b", [figures.Series("decloco", "decloco", [{"generation": x,
                                                                                     "median": np.linspace(-1.5, 0.4, 10)}])])])
    figure.canvas.draw()
    labels = [label.get_text() for label in figure.axes[0].get_yticklabels()]
    assert {"0", "-0.5", "-1"} <= set(labels) and len(labels) <= 9


def test_the_summary_figure_draws_each_kinds_profile_once_in_its_registry_colour():
    from matplotlib.colors import to_hex

    from decloco.controllers import CONTROLLERS
    from decloco.reporting import figures
    from decloco.reporting.statistics import performance_profile

    rng = np.random.default_rng(1)
    kinds = {"decloco": ("decloco-implicitfast", rng.normal(0.1, 0.2, (2, 40))),
             "wave": ("wave-four", rng.normal(0.2, 0.2, (3, 40))), "cpg": ("cpg-four", rng.normal(0.0, 0.2, (1, 40)))}
    figure = figures.summary_figure(kinds, "generated:40:9")
    (axes,) = figure.axes
    lines = [line for line in axes.get_lines() if line.get_linewidth() == 2.0]
    assert [to_hex(line.get_color()) for line in lines] == [CONTROLLERS[kind].colour.lower() for kind in kinds]
    share = performance_profile(kinds["wave"][1], [0.15]).share[0]
    assert lines[1].get_label() == f"wave: {share:.0%}\n(wave-four, 3 seeds)"
    assert lines[1].get_ydata() == pytest.approx(performance_profile(kinds["wave"][1], lines[1].get_xdata()).share)
    _legend_clear_of_every_axes(figure)
