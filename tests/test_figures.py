"""Figure smoke test: every figure the jobs write, made from tiny synthetic data (no
training), is a valid, non-trivial image whose titles, axis labels and legends say what
it shows."""

import itertools
import math
import types

import imageio.v2 as imageio
import matplotlib
import numpy as np
import pytest
from _scripts import load_script

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from aibojax import field as fieldlib  # noqa: E402
from aibojax.io.walk_table import WalkTable, write_walk_table  # noqa: E402
from aibojax.learn import walk_outputs  # noqa: E402
from aibojax.learn.walk_objective import CellGrid, FitnessWeights, make_cells  # noqa: E402
from aibojax.localization import evaluation as loc_eval  # noqa: E402
from aibojax.match import render  # noqa: E402
from aibojax.motion.walk import DEFAULT_VECTOR, LOWER, PARAM_NAMES, PARAM_UNITS, UPPER  # noqa: E402

eval_vision = load_script("eval/eval_vision.py")
eval_walk = load_script("eval/eval_walk.py")


def check_image(path, min_size=(300, 200), min_colours=50) -> np.ndarray:
    """``path`` holds a PNG or GIF of at least ``min_size`` (width, height) pixels with
    real content: more than ``min_colours`` distinct colours and a spread of values.
    Returns the first frame (H, W, 3)."""
    head = path.read_bytes()[:8]
    assert head == b"\x89PNG\r\n\x1a\n" or head[:6] in (b"GIF87a", b"GIF89a"), path
    image = np.asarray(imageio.imread(path))[..., :3]
    assert image.shape[1] >= min_size[0] and image.shape[0] >= min_size[1], image.shape
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > min_colours
    assert image.std() > 10
    return image


def titled_axes(fig):
    """The figure's plotting axes (colour bars left out); each must have a title."""
    axes = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert axes and all(ax.get_title() for ax in axes), [ax.get_title() for ax in axes]
    return axes


def legend_texts(fig) -> list[str]:
    legends = [*fig.legends, *(ax.get_legend() for ax in fig.axes)]
    return [t.get_text() for leg in legends if leg is not None for t in leg.get_texts()]


def test_walk_learning_curve_is_small_multiples(tmp_path):
    grid = CellGrid(num_directions=4, types=(FitnessWeights(name="fast"),
                                             FitnessWeights(name="stable")),
                    backward=(False, True))
    cells = make_cells(grid)
    rng = np.random.default_rng(0)
    history = [{"iteration": it, "cell": c, "label": cells.label(c),
                "score": 0.05 * it + rng.normal(0, 0.02),
                "term_speed": 0.06 * it + rng.normal(0, 0.02)}
               for it in range(1, 7) for c in range(len(cells))]
    fig = walk_outputs.learning_curve_figure(history, cells)
    axes = titled_axes(fig)
    assert len(axes) == 8  # (2 types x 2 ways) rows of score | speed
    titles = {ax.get_title() for ax in axes}
    assert "walk type 'stable', backward: speed" in titles
    assert all(ax.get_ylabel() for ax in axes) and axes[-1].get_xlabel() == "iteration"
    assert all(len(ax.get_lines()) == 5 for ax in axes)  # 4 directions and their mean
    assert {"\u0398 = +90\u00b0", "mean over \u0398"} <= set(legend_texts(fig))
    assert fig.get_suptitle()
    plt.close(fig)
    walk_outputs.plot_learning_curve(history, cells, tmp_path / "learning_curve.png")
    check_image(tmp_path / "learning_curve.png", (1000, 900))


def test_speed_polar_plot(tmp_path):
    rows = [{"walk_type": "fast", "direction": "forward", "theta_deg": d,
             "speed_mean": 0.3 + 0.1 * math.cos(math.radians(d))} for d in range(-135, 181, 45)]
    eval_walk.polar_plot(rows, tmp_path / "speed_polar.png")
    check_image(tmp_path / "speed_polar.png")


def test_localization_figures_name_methods_and_span_the_field(tmp_path):
    cfg = loc_eval.LocalizationEvalConfig(steps=50, kidnap_step=25, dt=0.1, robots=4)
    rng = np.random.default_rng(1)
    labels = [loc_eval.method_label(s) for s in cfg.methods]
    assert labels == ["PLPDL, 32 break points", "Markov grid, 20 cm cells",
                      "MCL, 1000 particles"]
    errors = {name: np.abs(rng.normal(0.3, 0.1, (4, 50))) for name in labels}
    fig = loc_eval.error_figure(errors, cfg)
    (ax,) = titled_axes(fig)
    assert ax.get_xlabel() == "time (s)" and "(m)" in ax.get_ylabel()
    assert set(legend_texts(fig)) == {*labels, "kidnap"}
    loc_eval.write_figure(tmp_path / "error.png", fig)
    check_image(tmp_path / "error.png")

    grids = loc_eval.density_grids()
    truth = np.array([0.5, -0.4, 1.0])
    gauss = [np.exp(-0.5 * ((g - t) / 0.2) ** 2) / (0.2 * math.sqrt(2 * math.pi))
             for g, t in zip(grids, truth, strict=True)]
    fig = loc_eval.densities_figure(labels[0], [(5, gauss, truth), (40, gauss, truth)])
    axes = titled_axes(fig)
    assert len(axes) == 6 and labels[0] in fig.get_suptitle()
    f = fieldlib.DEFAULT_FIELD
    assert axes[0].get_xlim() == pytest.approx((-f.carpet_length / 2, f.carpet_length / 2))
    assert axes[1].get_xlim() == pytest.approx((-f.carpet_width / 2, f.carpet_width / 2))
    assert axes[2].get_xlim() == pytest.approx((-math.pi, math.pi))
    assert [ax.get_xlabel() for ax in axes[:3]] == ["x (m)", "y (m)", "\u03b8 (rad)"]
    assert axes[0].get_ylabel() == "density (1/m)"
    assert {"belief density", "true value", "field lines"} <= set(legend_texts(fig))
    loc_eval.write_figure(tmp_path / "densities.png", fig)
    check_image(tmp_path / "densities.png", (800, 400))


def test_vision_figures_title_every_column_and_stage(tmp_path):
    rng = np.random.default_rng(2)
    raw = rng.integers(0, 255, (2, 160, 208, 3), dtype=np.uint8)
    truth = np.repeat(np.arange(9), 160 * 208 * 2 // 9 + 1)[: 2 * 160 * 208].reshape(2, 160, 208)
    classes = np.where(rng.random(truth.shape) < 0.9, truth, 8)
    fig = eval_vision.classified_figure(raw, classes, truth)
    axes = fig.axes
    assert [ax.get_title().split("\n")[0] for ax in axes[:3]] == [
        "camera image (raw)", "classified by the colour LUT", "true classes (renderer)"]
    agreement = f"{100 * np.mean(classes[1] == truth[1]):.1f}% of pixels as in truth"
    assert axes[0].get_ylabel() == "frame 0" and axes[4].get_title() == agreement
    assert "orange" in legend_texts(fig) and "unknown" in legend_texts(fig)
    eval_vision._write_figure(tmp_path / "classified.png", fig)
    check_image(tmp_path / "classified.png", (900, 500))

    panels = [raw[0], raw[1], eval_vision.CLASS_RGB[classes[0]],
              eval_vision._blob_view(rng.integers(0, 50, (160, 208))), raw[0]]
    fig = eval_vision.debug_figure(panels, 3)
    assert [ax.get_title() for ax in fig.axes] == list(eval_vision.STAGE_TITLES)
    assert "frame 3" in fig.get_suptitle()
    eval_vision._write_figure(tmp_path / "debug_03.png", fig)
    check_image(tmp_path / "debug_03.png", (1500, 300))


def _summary(names):
    def record(rng):
        w, d = rng.uniform(0, 0.6), rng.uniform(0, 0.3)
        return {"matches": 20, "win_rate": w, "draw_rate": d, "loss_rate": 1 - w - d,
                "win_rate_ci95": (max(w - 0.2, 0), min(w + 0.2, 1)),
                "mean_goal_diff": 3 * w - 1, "mean_goal_diff_ci95": (3 * w - 1.5, 3 * w - 0.5)}

    rng = np.random.default_rng(3)
    pairings = [{"a": a, "b": b, **record(rng)}
                for i, a in enumerate(names) for b in names[i + 1:]]
    return {"pairings": pairings, "strategies": {n: record(rng) for n in names}}


def test_round_robin_labels_do_not_overlap(tmp_path):
    fig = render.round_robin_figure(_summary(["fuzzy_tsd", "all_attack", "all_defence",
                                              "random", "long_strategy_name"]))
    axes = titled_axes(fig)
    assert all(ax.get_xlabel() for ax in axes)
    assert fig.get_suptitle().endswith("200 matches, 20 per pairing")  # 10 pairings
    assert set(legend_texts(fig)) == {"win", "draw", "loss"}
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in axes:
        boxes = [t.get_window_extent(renderer) for t in ax.get_yticklabels() if t.get_text()]
        assert len(boxes) >= 5
        for a, b in itertools.combinations(boxes, 2):
            assert not a.overlaps(b), (a, b)
    assert "all_attack vs random" in [t.get_text() for t in axes[1].get_yticklabels()]
    # The legend hides no bar of the pairings (it once covered the last one).
    legend = axes[1].get_legend().get_window_extent(renderer)
    bars = [p.get_window_extent(renderer) for p in axes[1].patches if p.get_width() > 0]
    assert len(bars) >= 10 and not any(legend.overlaps(b) for b in bars)
    render._save_figure(fig, tmp_path / "round_robin.png")
    check_image(tmp_path / "round_robin.png")


def test_ball_heatmap_has_the_field_in_metres(tmp_path):
    rng = np.random.default_rng(4)
    fig = render.ball_heatmap_figure(rng.normal(0, 1, (500, 2)), title="ball positions")
    (ax,) = titled_axes(fig)
    assert ax.get_xlabel().startswith("x (m)") and ax.get_ylabel() == "y (m)"
    assert ax.get_xlim()[1] == pytest.approx(fieldlib.DEFAULT_FIELD.carpet_length / 2 + 0.05)
    render._save_figure(fig, tmp_path / "ball_heatmap.png")
    check_image(tmp_path / "ball_heatmap.png")


def test_replay_names_the_teams(tmp_path):
    t = 3
    trace = types.SimpleNamespace(
        poses=np.tile(np.linspace(-2, 2, 8)[:, None] * [1, 0.3, 0.5], (t, 1, 1)),
        ball_xy=np.tile([0.2, 0.1], (t, 1)), score=np.tile([1, 2], (t, 1)),
        leds=np.ones((t, 8, 3), bool))
    path = tmp_path / "replay.gif"
    render.replay(trace, path, dt=0.1, teams=("fuzzy_tsd", "all_attack"))
    frames = imageio.mimread(path)
    assert len(frames) == t
    first = check_image(path)
    # The header above the carpet holds the team names, each in its team's colour.
    header = first[: first.shape[0] // 10].reshape(-1, 3).astype(int)
    for colour in render.TEAM_COLOURS:
        rgb = np.array([int(colour[i:i + 2], 16) for i in (1, 3, 5)])
        assert np.sum(np.abs(header - rgb).sum(axis=1) < 40) > 30, colour


def test_play_renders_a_walk_table_entry(tmp_path, capsys):
    play = pytest.importorskip("aibojax.play")
    n = 2
    table = WalkTable(
        param_names=PARAM_NAMES, param_units=tuple(PARAM_UNITS[p] for p in PARAM_NAMES),
        walk_type=np.array(["fast"] * n), theta=np.array([0.0, math.pi / 2]),
        direction=np.array(["forward"] * n), params=np.tile(DEFAULT_VECTOR, (n, 1)),
        speed_mean=np.full(n, 0.12), speed_std=np.full(n, 0.01), drift=np.zeros(n),
        fall_rate=np.zeros(n), roll_pitch_rms=np.full(n, 0.02), num_worlds=np.full(n, 10),
        config_hash="0" * 64, created="2026-12-16T00:00:00+00:00",
        lower=LOWER.astype(np.float64), upper=UPPER.astype(np.float64))
    path = tmp_path / "walk_table.json"
    write_walk_table(path, table)
    assert play.main(["--table", str(path), "--list"]) == 0
    assert capsys.readouterr().out.split() == ["fast/+0/forward", "fast/+90/forward"]
    assert play.main(["--table", str(path), "--cell", "fast/+45/forward"]) == 2
    assert "its cells: fast/+0/forward, fast/+90/forward" in capsys.readouterr().err
    assert play.main(["--table", str(tmp_path), "--out", str(tmp_path / "x.mp4")]) == 2
    assert "Is a directory" in capsys.readouterr().err

    out = tmp_path / "walk.mp4"
    status = play.main(["--table", str(path), "--cell", "fast/+90/forward", "--seconds", "0.8",
                        "--out", str(out)])
    if status == 1 and "offscreen OpenGL" in capsys.readouterr().err:
        pytest.skip("no offscreen GL here")
    assert status == 0
    frames = imageio.mimread(out, memtest=False)
    assert len(frames) == 20  # 0.8 s at 25 frames per second
    assert frames[0].shape == (240, 320, 3) and frames[0].std() > 10
    assert np.mean(np.abs(frames[-1].astype(int) - frames[0])) > 1  # the robot moved
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
