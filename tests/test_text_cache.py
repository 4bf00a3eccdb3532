"""Text drawn from the process-wide caches: the pixels and measures of matplotlib's own Agg.

Oracle: ``RendererAgg`` (through ``FigureCanvasAgg``) on the same figure. Each figure is
drawn twice by the caching canvas, so that the second draw comes from the caches; strings
repeat at whole-pixel shifts (a cached glyph moved) and at other fractions of a pixel.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.transforms import IdentityTransform

from sea_hinf.outputs import text_cache
from sea_hinf.outputs.text_cache import CachingCanvas, CachingRenderer

STRINGS = ("0", "10⁴", "−10³", "0.25", "frequency (rad/s)", "±1.0e-03", "two\nlines", "H-infinity")
SHIFTS = ((0.0, 0.0), (1.0, 0.0), (7.0, 3.0), (0.3, 0.0), (0.0, 0.55), (12.71, 5.02))


def _figure(texts: list[tuple[float, float, str, float, float, dict]]) -> Figure:
    """A figure of ``(x, y, string, size, angle, style)`` texts, placed in pixels."""
    fig = Figure(figsize=(4.0, 3.0), dpi=120)
    for x, y, s, size, angle, style in texts:
        fig.text(x, y, s, fontsize=size, rotation=angle, transform=IdentityTransform(), **style)
    return fig


def _pixels(fig: Figure, canvas_type: type) -> np.ndarray:
    canvas = canvas_type(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba()).copy()


def _texts(rng: np.random.Generator, count: int) -> list[tuple]:
    styles = ({}, {"color": "tab:blue", "alpha": 0.6}, {"antialiased": False}, {"ha": "right"})
    texts = []
    for _ in range(count):
        s = STRINGS[rng.integers(len(STRINGS))]
        size, angle = rng.choice([7.0, 9.0, 10.0, 11.0]), rng.choice([0.0, 90.0, 30.0])
        x, y = rng.uniform(20.0, 300.0), rng.uniform(20.0, 300.0)
        style = styles[rng.integers(len(styles))]
        for dx, dy in SHIFTS[: rng.integers(1, len(SHIFTS) + 1)]:
            texts.append((x + dx, y + dy, s, size, angle, style))
    return texts


def _check_identical(seed: int, count: int) -> None:
    fig = _figure(_texts(np.random.default_rng(seed), count))
    theirs = _pixels(fig, FigureCanvasAgg)
    for _ in range(2):  # the second draw from the caches
        np.testing.assert_array_equal(_pixels(fig, CachingCanvas), theirs)


@pytest.mark.parametrize("seed", range(3))
def test_cached_text_has_matplotlibs_pixels(seed):
    _check_identical(seed, 6)


def test_one_point_in_every_style_has_matplotlibs_pixels():
    """The same glyphs at the same pixel fraction, in each style a bitmap depends on."""
    styles = [
        (size, angle, style)
        for size in (7.0, 10.0)
        for angle in (0.0, 90.0)
        for style in ({}, {"antialiased": False})
    ]
    for s in ("10⁴", "frequency (rad/s)"):
        fig = _figure([(80.0, 100.0, s, size, angle, style) for size, angle, style in styles])
        theirs = _pixels(fig, FigureCanvasAgg)
        for single in styles:  # each alone, drawn after the others filled the caches
            alone = _pixels(_figure([(80.0, 100.0, s, *single)]), CachingCanvas)
            oracle = _pixels(_figure([(80.0, 100.0, s, *single)]), FigureCanvasAgg)
            np.testing.assert_array_equal(alone, oracle)
        np.testing.assert_array_equal(_pixels(fig, CachingCanvas), theirs)


@pytest.mark.oracle
@pytest.mark.parametrize("seed", range(3, 40))
def test_cached_text_has_matplotlibs_pixels_many(seed):
    _check_identical(seed, 30)


@pytest.mark.skipif(not text_cache.ACTIVE, reason="caches off: matplotlib not verified")
def test_a_plot_drawn_again_rasterizes_no_glyph():
    """The caches pay: the same figure drawn again lays out and rasterizes nothing new."""
    fig = _figure(_texts(np.random.default_rng(7), 8))
    _pixels(fig, CachingCanvas)
    sizes = [len(text_cache._glyphs), len(text_cache._layouts), len(text_cache._metrics)]
    _pixels(fig, CachingCanvas)
    assert [len(text_cache._glyphs), len(text_cache._layouts), len(text_cache._metrics)] == sizes


@pytest.mark.skipif(not text_cache.ACTIVE, reason="caches off: matplotlib not verified")
def test_another_thread_lays_out_with_its_own_fonts():
    """matplotlib gives each thread its own font objects: no layout is shared across threads."""
    fig = _figure(_texts(np.random.default_rng(8), 4))
    here = _pixels(fig, CachingCanvas)
    before = len(text_cache._layouts)
    there = []
    worker = threading.Thread(target=lambda: there.append(_pixels(fig, CachingCanvas)))
    worker.start()
    worker.join()
    assert len(text_cache._layouts) > before
    np.testing.assert_array_equal(there[0], here)


@pytest.mark.parametrize("s", STRINGS)
@pytest.mark.parametrize("size", [7.0, 10.0])
def test_text_extents_are_matplotlibs(s, size):
    """Metrics and font heights (the hook of ``Text._get_layout``) as matplotlib finds them."""
    boxes = []
    for canvas_type in (FigureCanvasAgg, CachingCanvas, CachingCanvas):
        fig = _figure([(50.0, 60.0, s, size, 0.0, {})])
        renderer = canvas_type(fig).get_renderer()
        boxes.append(fig.texts[0].get_window_extent(renderer).bounds)
    assert boxes[1] == boxes[0] and boxes[2] == boxes[0]


def test_a_full_cache_is_emptied(monkeypatch):
    monkeypatch.setattr(text_cache, "MAX_ENTRIES", 2)
    renderer = CachingRenderer(100, 100, 120)
    prop = _figure([(0.0, 0.0, "x", 10.0, 0.0, {})]).texts[0].get_fontproperties()
    widths = [renderer.get_text_width_height_descent(s, prop, False)[0] for s in "abcab"]
    assert len(text_cache._metrics) <= 2
    assert widths[3:] == widths[:2]


def test_a_forked_child_draws_with_fonts_of_its_own(tmp_path):
    """``seahinf synth`` draws half its plots in a forked child (``isolation.run_split``), and
    a second spec's plots come after the first's filled the caches: font objects cannot
    cross a fork, so the child lays the cached strings out again with its own fonts, and
    both halves, drawing the same strings at new pixel fractions at once, get matplotlib's
    pixels."""
    from sea_hinf.isolation import run_split

    _pixels(_figure([(40.0, 40.0 + 9 * i, s, 10.0, 0.0, {}) for i, s in enumerate(STRINGS)]),
            CachingCanvas)  # fmt: skip

    def texts(index: int) -> list[tuple]:
        rng = np.random.default_rng(index)
        return [(rng.uniform(10, 300), rng.uniform(10, 300), s, 10.0, 0.0, {})
                for _ in range(25) for s in STRINGS]  # fmt: skip

    def draw(index: int):
        return lambda: np.save(
            tmp_path / f"{index}.npy", _pixels(_figure(texts(index)), CachingCanvas)
        )

    run_split([draw(i) for i in range(4)])
    for i in range(4):
        theirs = _pixels(_figure(texts(i)), FigureCanvasAgg)
        np.testing.assert_array_equal(np.load(tmp_path / f"{i}.npy"), theirs)
