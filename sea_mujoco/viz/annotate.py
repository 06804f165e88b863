"""Text and live plots drawn on video frames with Pillow, cheaply.

What does not change from frame to frame is drawn once: the legend (an RGBA
image, premultiplied, that each frame blends into its corner with numpy) and
the panel's axes and its curves over the whole run (each frame copies the part
left of its k). A frame draws only its header line and the panel's running
feasibility share as text. Colours match the in-scene overlays of
`sea_mujoco.viz.render`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from sea_mujoco.config import Config
from sea_mujoco.experiments.episode import EpisodeLog

#: Colours (RGB 0-255) shared with the scene overlays.
COLOURS = {
    "robot": (51, 102, 230),
    "human": (230, 77, 51),
    "gamma": (230, 120, 100),
    "safe": (51, 204, 77),
    "active": (242, 26, 26),
    "goal": (26, 230, 51),
    "infeasible": (242, 26, 26),
    "inactive": (120, 120, 120),
}
#: Curve colour of each algorithm in the panel.
ALGO_COLOURS = {"sea": (80, 160, 255), "ssa": (255, 165, 40), "none": (200, 200, 200)}
TEXT = (240, 240, 240)
BACKGROUND = (20, 24, 30)


def font(size: int) -> ImageFont.FreeTypeFont:
    """Pillow's bundled scalable font at `size` pixels."""
    return ImageFont.load_default(size)


def legend_items(algorithm: str) -> list[tuple[str, str, tuple[int, int, int]]]:
    """(swatch kind, label, colour) of each legend line for a run of `algorithm`."""
    region = "Gamma(k), 3-sigma" if algorithm == "sea" else "SSA margin circle"
    items = [
        ("disc", region, COLOURS["gamma"]),
        ("ring", "the same grown by the body", COLOURS["gamma"]),
        ("ring", "d_min ring (green)", COLOURS["safe"]),
        ("ring", "red: a safety row is active", COLOURS["active"]),
        ("line", "robot trail", COLOURS["robot"]),
        ("line", "human trail", COLOURS["human"]),
        ("disc", "goal", COLOURS["goal"]),
    ]
    return items if algorithm != "none" else items[2:]


class FrameLabels:
    """The header (algorithm, t, k, QP state) and the legend of one run's frames.

    Args:
        log: the run (its algorithm, t and qp_ok per step).
        width, height: frame size (pixels); text scales with the height.
        title: header text before the time (default: the algorithm, upper case).
        legend: draw the legend (bottom left).
    """

    def __init__(
        self,
        log: EpisodeLog,
        width: int,
        height: int,
        title: str | None = None,
        legend: bool = True,
    ) -> None:
        self.log = log
        self.size = max(10, height // 36)
        self.font = font(self.size)
        self.title = title if title is not None else log.algorithm.upper()
        self.header_h = self.size + 8
        self._dark = np.array(BACKGROUND, np.float32) * 0.6  # the header darkens 60%
        self.legend = self._legend(log.algorithm, height) if legend else None
        if self.legend is not None:  # premultiplied once: a frame only blends
            alpha = self.legend[..., 3:4].astype(np.float32) / 255.0
            self._legend_rgb = self.legend[..., :3] * alpha
            self._legend_keep = 1.0 - alpha

    def _legend(self, algorithm: str, height: int) -> np.ndarray:
        items = legend_items(algorithm)
        s, pad = self.size, 4
        line_h = s + 3
        w = pad * 3 + s + max(int(self.font.getlength(label)) for _, label, _ in items)
        image = Image.new("RGBA", (w, pad * 2 + line_h * len(items)), BACKGROUND + (150,))
        draw = ImageDraw.Draw(image)
        for i, (kind, label, colour) in enumerate(items):
            y = pad + i * line_h
            box = (pad, y + 2, pad + s - 2, y + s)
            if kind == "disc":
                draw.ellipse(box, fill=colour + (200,))
            elif kind == "ring":
                draw.ellipse(box, outline=colour + (255,), width=2)
            else:
                draw.line((pad, y + s // 2 + 1, pad + s - 2, y + s // 2 + 1), colour + (255,), 3)
            draw.text((pad * 2 + s, y), label, TEXT + (255,), font=self.font)
        self._legend_y = height - image.height
        return np.asarray(image)

    def header_text(self, k: int) -> str:
        """The header of step k: title, time (s), k and the QP state."""
        state = "" if self.log.qp_ok[k] else "   QP infeasible: least-violation brake"
        return f"{self.title}   t = {self.log.t[k]:5.1f} s   k = {k:3d}{state}"

    def draw(self, frame: np.ndarray, k: int) -> np.ndarray:
        """Draw the labels of step k on `frame` (H, W, 3) in place; returns it."""
        h = min(self.header_h, frame.shape[0])
        strip = Image.fromarray((frame[:h] * 0.4 + self._dark).astype(np.uint8))
        colour = TEXT if self.log.qp_ok[k] else COLOURS["infeasible"]
        ImageDraw.Draw(strip).text((6, 3), self.header_text(k), colour, font=self.font)
        frame[:h] = np.asarray(strip)
        if self.legend is not None:
            y = max(0, self._legend_y)
            h = min(frame.shape[0] - y, self.legend.shape[0])
            w = min(frame.shape[1], self.legend.shape[1])
            top = self.legend.shape[0] - h  # rows cut off when the frame is short
            region = frame[y : y + h, :w]
            keep, rgb = self._legend_keep[top:, :w], self._legend_rgb[top:, :w]
            region[...] = (region * keep + rgb).astype(np.uint8)
        return frame


class Panel:
    """A side panel of live plots: closest distance, margin and QP feasibility against k.

    Axes, labels, the d_min line and every curve over the whole run are drawn
    once (Pillow lines); the frame of step k shows the curves left of k.

    Args:
        logs: (name, log) of each run; curves in `ALGO_COLOURS`.
        cfg: for d_min.
        width, height: the panel's size (pixels).
    """

    def __init__(
        self, logs: Sequence[tuple[str, EpisodeLog]], cfg: Config, width: int, height: int
    ) -> None:
        self.logs = list(logs)
        self.width, self.height = width, height
        self.font = font(max(10, height // 36))
        n = max(log.steps for _, log in self.logs)
        self.n = n
        top, gap = 2 * self.font.size + 14, self.font.size + 14
        plot_h = (height - top - 3 * gap) // 3
        self.boxes = [
            (44, top + i * (plot_h + gap), width - 10, top + i * (plot_h + gap) + plot_h)
            for i in range(3)
        ]
        d = np.concatenate([log.distance.min(axis=1) for _, log in self.logs])
        d_max = max(float(np.nanmax(d)), cfg.d_min) * 1.05
        lam = np.concatenate([_margin(log) for _, log in self.logs])
        lam = lam[np.isfinite(lam) & (lam > 0)]
        lo, hi = (np.log10(lam.min()), np.log10(lam.max())) if lam.size else (-1.0, 1.0)
        lo, hi = np.floor(lo), max(np.ceil(hi), np.floor(lo) + 1)
        self._d_range, self._lam_range = (0.0, d_max), (lo, hi)
        background = self._background(cfg)
        self.background = np.asarray(background)
        self.full = np.asarray(self._draw_curves(background.copy()))

    def _x(self, k: np.ndarray) -> np.ndarray:
        x0, _, x1, _ = self.boxes[0]
        return x0 + (x1 - x0) * k / max(self.n - 1, 1)

    def _y(self, box: int, value: np.ndarray, lo: float, hi: float) -> np.ndarray:
        _, y0, _, y1 = self.boxes[box]
        return y1 - (y1 - y0) * (np.clip(value, lo, hi) - lo) / (hi - lo)

    def _background(self, cfg: Config) -> Image.Image:
        image = Image.new("RGB", (self.width, self.height), BACKGROUND)
        draw = ImageDraw.Draw(image)
        x = 6.0
        for name, _ in self.logs:  # each name in its curve's colour
            draw.text((x, 4), name.upper(), ALGO_COLOURS.get(name, TEXT), font=self.font)
            x += self.font.getlength(name.upper() + "   ")
        titles = (
            "closest distance (m)",
            f"margin lambda ({'m' if cfg.index == 'approach' else 'm^2/s'}, log)",
            "QP feasible (active steps)",
        )
        ticks = [
            [(v, f"{v:g}") for v in (0.0, cfg.d_min, round(self._d_range[1]))],
            [(v, f"1e{int(v)}") for v in self._lam_range],
            [],
        ]
        for i, box in enumerate(self.boxes):
            x0, y0, _, _ = box
            draw.rectangle(box, outline=(90, 90, 90))
            draw.text((x0, y0 - self.font.size - 3), titles[i], TEXT, font=self.font)
            lo, hi = (self._d_range, self._lam_range, (0.0, 1.0))[i]
            for value, label in ticks[i]:
                y = float(self._y(i, np.array(value), lo, hi))
                draw.text((4, y - self.font.size / 2), label, (170, 170, 170), font=self.font)
        x0, _, x1, _ = self.boxes[0]
        y = float(self._y(0, np.array(cfg.d_min), *self._d_range))
        draw.line((x0, y, x1, y), COLOURS["active"], 1)
        draw.text((x1 - 40, y - self.font.size - 1), "d_min", COLOURS["active"], font=self.font)
        return image

    def _draw_curves(self, image: Image.Image) -> Image.Image:
        """Every curve over the whole run; a frame shows the part left of its k."""
        draw = ImageDraw.Draw(image)
        _, y0, _, y1 = self.boxes[2]
        band = (y1 - y0) / len(self.logs)
        palette = (COLOURS["inactive"], COLOURS["safe"], COLOURS["infeasible"])
        self._shares = []
        for i, (name, log) in enumerate(self.logs):
            colour = ALGO_COLOURS.get(name, TEXT)
            k = np.arange(log.steps)
            x = self._x(k)
            distance = self._y(0, log.distance.min(axis=1), *self._d_range)
            draw.line(list(zip(x, distance, strict=True)), colour, 2)
            with np.errstate(divide="ignore", invalid="ignore"):
                lam = self._y(1, np.log10(_margin(log)), *self._lam_range)
            finite = np.isfinite(lam)
            for run in np.split(k, np.flatnonzero(np.diff(finite)) + 1):
                if run.size > 1 and finite[run[0]]:
                    draw.line(list(zip(x[run], lam[run], strict=True)), colour, 2)
            active = log.active.any(axis=1)
            state = np.where(~active, 0, np.where(log.qp_ok, 1, 2))  # inactive, feasible, not
            top = y0 + i * band
            for j in k:
                xb = x[j + 1] if j + 1 < x.size else x[j] + 1
                draw.rectangle((x[j], top + 1, xb, top + band - 2), palette[state[j]])
            # running share of feasible QPs among active steps, for the label
            feasible = np.cumsum(state == 1)
            seen = np.cumsum(active)
            self._shares.append((name, colour, top, feasible, seen))
        return image

    def frame(self, k: int) -> np.ndarray:
        """The panel at step k, (height, width, 3) uint8."""
        out = self.background.copy()
        x0 = self.boxes[0][0]
        x_k = int(round(float(self._x(np.array(min(k, self.n - 1))))))
        out[:, x0 : x_k + 1] = self.full[:, x0 : x_k + 1]
        out[self.boxes[0][1] : self.boxes[2][3], x_k] = 200  # the cursor at k
        label = Image.fromarray(out[:, :x0])
        draw = ImageDraw.Draw(label)
        for name, colour, top, feasible, seen in self._shares:
            j = min(k, seen.size - 1)
            share = f"{feasible[j] / seen[j]:.0%}" if seen[j] else "-"
            draw.text((2, top), f"{name.upper()[:3]}", colour, font=self.font)
            draw.text((2, top + self.font.size), share, colour, font=self.font)
        out[:, :x0] = np.asarray(label)
        return out


def _margin(log: EpisodeLog) -> np.ndarray:
    """The largest known margin over humans per step (m, or m^2/s for the paper's index),
    NaN where none is known."""
    known = np.isfinite(log.margin)
    best = np.where(known, log.margin, -np.inf).max(axis=1)
    return np.where(known.any(axis=1), best, np.nan)
