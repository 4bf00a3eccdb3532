"""Text laid out and rasterized once per process: the metrics, layouts and glyphs of the plots.

Why: text was the largest part of the plotting time of ``seahinf synth`` (about 0.2 of its
0.48 s CPU, benchmarks/process_bench.py). matplotlib caches text metrics per renderer, and
every figure has its own, so the strings the figures share (tick labels, axis labels, legend
entries) were laid out again in each; the font's height metrics were read from its tables at
every text measurement (442 of them in one synth), and every glyph was rasterized anew. A
:class:`CachingRenderer` keeps all three for the process, each keyed on everything it depends
on, so that it draws the pixels of matplotlib's own ``RendererAgg`` (tests/test_text_cache.py
compares them on strings, sizes, angles and subpixel positions).

A glyph's bitmap depends on where its pen falls within a pixel: FreeType places the outline
at 1/64 pixel, then rasterizes. So a glyph is keyed on that fraction, and its bitmap is
stored relative to the whole pixel, to which it moves unchanged (FreeType's outline
coordinates are integers in 1/64 pixel: a whole-pixel shift shifts every cell alike). About
a third of the glyphs of a synth are repeats at the same fraction. The caches are emptied
when they reach :data:`MAX_ENTRIES`, so that a long batch does not grow them without bound.

A layout holds the thread's own font objects (matplotlib's ``get_font`` gives each thread
its own): it is kept per thread. The glyph loop follows matplotlib 3.11's
``RendererAgg.draw_text`` (``FT2Font._layout``, ``_set_transform``, ``_render_glyph``,
``draw_text_image``): with any matplotlib but the versions in :data:`VERIFIED`, the canvas
is matplotlib's own.
"""

from __future__ import annotations

import math
import os
import threading

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg, RendererAgg, get_hinting_flag
from matplotlib.font_manager import FontProperties, fontManager, get_font
from matplotlib.ft2font import FT2Font, RenderMode

MAX_ENTRIES = 50_000
"""Entries per cache before it is emptied: about 15 MB of glyphs; a synth makes about 1,300."""
VERIFIED = ((3, 11),)
"""matplotlib versions (major, minor) whose private text interface the caches were checked
against (tests/test_text_cache.py compares every pixel with matplotlib's own renderer). On
any other, :class:`CachingCanvas` is matplotlib's ``FigureCanvasAgg`` unchanged: a release
may keep those private names and change what they do. Add a version here once the tests
pass on it."""
ACTIVE = (
    tuple(int(part) for part in matplotlib.__version__.split(".")[:2]) in VERIFIED
    and hasattr(FT2Font, "_layout")
    and hasattr(FT2Font, "_render_glyph")
)
"""Whether the caches are used (a verified matplotlib, drawing text glyph by glyph)."""
HEIGHT_TABLES = (  # matplotlib's Text._get_layout, in its order
    ("OS/2", "sTypoLineGap", "sTypoAscender", "sTypoDescender"),
    ("hhea", "lineGap", "ascent", "descent"),
)

_fonts: dict[FontProperties, tuple[str, ...]] = {}
_metrics: dict[tuple, tuple[float, float, float]] = {}
_heights: dict[tuple, tuple[float | None, float | None, float | None]] = {}
_layouts: dict[tuple, list[tuple[FT2Font, int, float, float]]] = {}
_glyphs: dict[tuple, tuple[np.ndarray, int, int]] = {}


class CachingRenderer(RendererAgg):
    """matplotlib's Agg renderer, with its text metrics, layouts and glyphs cached process-wide.

    Mathtext and TeX go to ``RendererAgg`` unchanged (the plots use neither).
    """

    def get_text_width_height_descent(self, s, prop, ismath):
        """Width, height and descent of ``s`` in pixels, as ``RendererAgg`` measures them."""
        if ismath:
            return super().get_text_width_height_descent(s, prop, ismath)
        key = (s, *self._font_key(prop))
        found = _metrics.get(key)
        if found is None:
            found = _remember(_metrics, key, super().get_text_width_height_descent(s, prop, False))
        return found

    def _get_font_height_metrics(self, prop):
        """Ascent, descent and line gap of ``prop``'s font, pixels; ``None`` without tables.

        The hook ``Text._get_layout`` asks a renderer first (matplotlib 3.11); the values are
        those it reads itself otherwise: the first of :data:`HEIGHT_TABLES` the font has.
        """
        key = self._font_key(prop)
        found = _heights.get(key)
        if found is None:
            found = _remember(_heights, key, _height_metrics(prop, self.dpi))
        return found

    def draw_text(self, gc, x, y, s, prop, angle, ismath=False, mtext=None):
        """Draw ``s`` as ``RendererAgg.draw_text`` does, from the cached layout and glyphs."""
        if ismath:
            return super().draw_text(gc, x, y, s, prop, angle, ismath, mtext)
        flags = get_hinting_flag()
        features = mtext.get_fontfeatures() if mtext is not None else None
        language = mtext.get_language() if mtext is not None else None
        # Its glyphs name the thread's font objects: each thread lays out for itself.
        key = (s, *self._font_key(prop), features, language, threading.get_ident())
        items = _layouts.get(key)
        if items is None:
            laid = self._prepare_font(prop)._layout(
                s, flags=flags, features=features, language=language
            )
            items = _remember(_layouts, key, [(i.ft_object, i.glyph_index, i.x, i.y) for i in laid])
        size = prop.get_size_in_points()
        cos, sin = math.cos(math.radians(angle)), math.sin(math.radians(angle))
        matrix = (0x10000 * np.array([[cos, -sin], [sin, cos]])).round().astype(int)
        mode = RenderMode.NORMAL if gc.get_antialiased() else RenderMode.MONO
        style = (size, self.dpi, flags, angle, mode)
        for font, glyph, dx, dy in items:
            pen_x = round(0x40 * (x + dx * cos - dy * sin))
            pen_y = round(0x40 * (self.height - y + dx * sin + dy * cos))  # FreeType's y is up
            glyph_key = (font, glyph, pen_x & 0x3F, pen_y & 0x3F, *style)
            found = _glyphs.get(glyph_key)
            if found is None:
                font.set_size(size, self.dpi)
                font._set_transform(matrix, [pen_x, pen_y])
                bitmap = font._render_glyph(glyph, flags, mode)
                buffer = bitmap.buffer
                if mode is RenderMode.MONO:
                    buffer *= 0xFF
                shift = (pen_x >> 6, pen_y >> 6)  # whole pixels
                found = (buffer, bitmap.left - shift[0], bitmap.top - shift[1])
                _remember(_glyphs, glyph_key, found)
            buffer, left, top = found
            self._renderer.draw_text_image(
                buffer,
                left + (pen_x >> 6),
                int(self.height) - (top + (pen_y >> 6)) + buffer.shape[0],
                0,
                gc,
            )
        return None

    def _font_key(self, prop) -> tuple:
        """What a text's metrics and glyphs depend on besides the string: fonts, size, dpi.

        The font files are looked up once per font properties (about 800 lookups a synth
        asked for a handful), keyed on a copy of them as matplotlib keys its own text
        metrics: rcParams changed while drawing are not seen, there as here.
        """
        fonts = _fonts.get(prop)
        if fonts is None:
            fonts = _remember(_fonts, prop.copy(), tuple(fontManager._find_fonts_by_props(prop)))
        return fonts, prop.get_size_in_points(), self.dpi, get_hinting_flag()


class CachingCanvas(FigureCanvasAgg):
    """``FigureCanvasAgg`` drawing with a :class:`CachingRenderer`."""

    def get_renderer(self) -> RendererAgg:
        """The canvas's renderer, made anew when the figure's pixel size or dpi changed."""
        if not ACTIVE:
            return super().get_renderer()
        key = (*self.get_width_height(physical=True), self.figure.dpi)
        if self._lastKey != key:
            self.renderer = CachingRenderer(*key)
            self._lastKey = key
        return self.renderer


def _height_metrics(prop, dpi: float) -> tuple[float | None, float | None, float | None]:
    font = get_font(fontManager._find_fonts_by_props(prop))
    for name, gap, ascent, descent in HEIGHT_TABLES:
        table = font.get_sfnt_table(name)
        if table is not None:
            units_per_em = font.get_sfnt_table("head")["unitsPerEm"]
            scale = 1 / units_per_em * prop.get_size_in_points() * dpi / 72
            return table[ascent] * scale, -table[descent] * scale, table[gap] * scale
    return None, None, None


def _forget_fonts() -> None:
    """Drop what holds font objects, in a forked child, as matplotlib drops its own.

    Font objects cannot be used across a fork: they share FreeType's library object with
    the parent (matplotlib's font_manager says so where it empties its font cache at a
    fork); a child drawing from the parent's layouts while the parent drew too failed with
    FreeType's "too many hints". Measures are numbers: they stay.
    """
    _layouts.clear()
    _glyphs.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_fonts)


def _remember(cache: dict, key: tuple, value):
    """Store ``value`` under ``key`` (emptying ``cache`` first when full); return it."""
    if len(cache) >= MAX_ENTRIES:
        cache.clear()
    cache[key] = value
    return value
