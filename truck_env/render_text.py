"""Text of the rendered frames: monospace glyphs drawn once by matplotlib's Agg, pasted with numpy.

Used by :class:`truck_env.render.TruckRenderer` for its header; matplotlib is imported only
when an atlas is built.
"""

from __future__ import annotations

import math

import numpy as np


class GlyphAtlas:
    """Monospace glyphs rendered once by Agg, then pasted with numpy.

    Agg text is the slow part of a frame (~70 µs per glyph); the header changes every frame,
    so its characters come from this atlas instead (~0.1 ms per line).
    """

    CHARS = "".join(chr(c) for c in range(32, 127)) + "°×−→←"

    def __init__(self, size_pt: float, dpi: float) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.font_manager import FontProperties

        prop = FontProperties(family="monospace", size=size_pt)
        probe = FigureCanvasAgg(Figure(figsize=(1, 1), dpi=dpi)).get_renderer()
        w10 = probe.get_text_width_height_descent("M" * 10, prop, ismath=False)[0]
        w20 = probe.get_text_width_height_descent("M" * 20, prop, ismath=False)[0]
        _, h, d = probe.get_text_width_height_descent("Mg|°", prop, ismath=False)
        self.advance_px = max(1, round((w20 - w10) / 10))  # the font's fixed advance
        pad = 2
        self.height_px = math.ceil(h) + 2 * pad
        slot = 2 * self.advance_px + 2 * pad  # room for ink outside the advance when drawn
        width_px = slot * len(self.CHARS)
        fig = Figure(figsize=(width_px / dpi, self.height_px / dpi), dpi=dpi,
                     facecolor="white")
        canvas = FigureCanvasAgg(fig)
        for i, ch in enumerate(self.CHARS):
            fig.text((i * slot + pad) / width_px, (math.ceil(d) + pad) / self.height_px, ch,
                     fontproperties=prop, ha="left", va="baseline", color="black")
        canvas.draw()
        grey = np.asarray(canvas.buffer_rgba())[..., 0].astype(np.float32)
        alpha = 1.0 - grey / 255.0
        self._cells = np.stack([alpha[:, i * slot + pad:i * slot + pad + self.advance_px]
                                for i in range(len(self.CHARS))])
        self._index = {ch: i for i, ch in enumerate(self.CHARS)}

    def paste(self, img: np.ndarray, row: int, col: int, text: str,
              rgb: tuple[int, int, int]) -> None:
        """Blend ``text`` into ``img`` (H, W, 3) uint8 with its top-left cell at (row, col)."""
        unknown = self._index["?"]
        alpha = np.concatenate(self._cells[[self._index.get(ch, unknown) for ch in text]],
                               axis=1)
        r1, c1 = min(img.shape[0], row + alpha.shape[0]), min(img.shape[1], col + alpha.shape[1])
        if r1 <= row or c1 <= col:
            return
        a = alpha[:r1 - row, :c1 - col, None]
        region = img[row:r1, col:c1].astype(np.float32)
        region += a * (np.asarray(rgb, dtype=np.float32) - region)
        img[row:r1, col:c1] = np.rint(region).astype(np.uint8)


__all__ = ["GlyphAtlas"]
