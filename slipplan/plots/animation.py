"""Animation of a verified walk: NAO as a stick-and-box figure in side, front and top views.

The robot is drawn where :mod:`slipplan.verification.skeleton` puts it (the verification's
placement), with the terrain, the planned footholds, the COM, and each stance foot's ground
force from the :class:`~slipplan.verification.verify.VerificationReport` with its friction
cone (half-angle ``arctan(mu)`` about the terrain normal) coloured by the utilisation
``|f_t| / (mu f_n)``. A time bar below shows each foot's contact and the current time. Built
without pyplot; frames are drawn by blitting the moving artists over the still background and
written with pillow (GIF) or matplotlib's ffmpeg writer (MP4, where installed).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib import colormaps
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon

from slipplan.plots.style import FOOT_COLOURS, UTILISATION_CMAP

if TYPE_CHECKING:
    from slipplan.verification.skeleton import Skeleton
    from slipplan.verification.surface import TerrainLike
    from slipplan.verification.verify import VerificationReport

__all__ = ["VIEWS", "WalkAnimation"]

#: View name -> (world axes drawn horizontally and vertically, axis labels).
VIEWS = {"side": (0, 2), "front": (1, 2), "top": (0, 1)}
_LABELS = ("x (m)", "y (m)", "z (m)")
#: Edges of a box whose corner i has bits (x, y, z) of i.
_BOX_EDGES = tuple((a, a | bit) for a in range(8) for bit in (1, 2, 4) if not a & bit)
FEET = ("left", "right")


def _polyline(points: np.ndarray, pairs: Sequence[tuple[int, int]]) -> np.ndarray:
    """Segments ``points[a] -> points[b]`` as one polyline (NaN between segments), (3 S, D)."""
    out = np.full((3 * len(pairs), points.shape[-1]), np.nan)
    a, b = np.array(pairs).T
    out[0::3], out[1::3] = points[a], points[b]
    return out


def _cone(apex: np.ndarray, normal: np.ndarray, mu: float, view: tuple[int, int], length: float):
    """The cone's section in a view: a triangle (3, 2) from the apex, half-angle arctan(mu)
    about the normal projected onto the view plane."""
    n = normal[list(view)]
    norm = float(np.hypot(*n))
    n = np.array([0.0, 1.0]) if norm < 1e-9 else n / norm
    phi = np.arctan(mu)
    rot = [np.array([[np.cos(s), -np.sin(s)], [np.sin(s), np.cos(s)]]) for s in (phi, -phi)]
    tip = apex[list(view)]
    return np.array([tip, tip + length * rot[0] @ n, tip + length * rot[1] @ n])


def _to_palette(rgba: np.ndarray) -> Any:
    """A GIF frame: one palette per frame (fast octree, so each keeps its own cone shades),
    whose near-white entry is made pure white (the octree averages the background with the
    anti-aliased edges)."""
    from PIL import Image

    frame = Image.fromarray(rgba[..., :3]).quantize(
        colors=96, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE
    )
    colours = np.array(frame.getpalette(), dtype=np.uint8).reshape(-1, 3)
    colours[np.all(colours >= 250, axis=1)] = 255
    frame.putpalette(colours.ravel().tolist())
    return frame


class WalkAnimation:
    """A figure of the walk and the artists that :meth:`update` moves to a frame.

    Args:
        skeleton: The robot's points at the frames.
        report: The verification of the same trajectory (forces, utilisation, mu, normals).
        terrain: Anything with vectorised ``height(x, y)``; ``None`` for level ground at 0.
        footholds: Planned ``(side, (x, y, z))`` footholds to mark, in order.
        title: First line of the title (e.g. the problem name and mu).
        force_scale_m_per_n: Length of a drawn force per newton (m/N); default: the
            robot's weight is drawn 0.12 m long.
        dpi: Resolution of the written frames (dots per inch).

    Attributes:
        figure: The matplotlib figure.
        axes: View name -> axes (``side``, ``front``, ``top``, ``time``).
        artists: ``(view, what)`` -> artist: ``links``, ``boxes``, ``com``, ``sole_left`` /
            ``sole_right`` (markers at the sole origins), ``force_left`` / ``force_right``
            and ``cone_left`` / ``cone_right`` (side and front views).
    """

    def __init__(
        self,
        skeleton: Skeleton,
        report: VerificationReport,
        *,
        terrain: TerrainLike | None = None,
        footholds: Sequence[tuple[str, Sequence[float]]] = (),
        title: str = "",
        force_scale_m_per_n: float | None = None,
        dpi: float = 80.0,
    ) -> None:
        self.skeleton, self.report, self.dpi = skeleton, report, dpi
        weight_n = report.mass_kg * 9.81
        self.force_scale = 0.12 / weight_n if force_scale_m_per_n is None else force_scale_m_per_n
        self.cmap, self.norm = colormaps[UTILISATION_CMAP], Normalize(0.0, 1.0)
        self.title = title
        self._bounds(footholds)
        span = self.hi - self.lo  # x, y, z extents of the drawing (m)
        # Third-angle layout at one scale: side (x-z) above top (x-y), front (y-z) beside the
        # side view; a time bar below. Figure width at most 11 in.
        scale = min(11.0 / (span[0] + span[1] + 0.25), 9.0 / (span[2] + span[1]))
        self.figure = fig = Figure(
            figsize=(scale * (span[0] + span[1]) + 1.6, scale * (span[2] + span[1]) + 1.9),
            layout="constrained",
            dpi=dpi,
        )
        grid = fig.add_gridspec(
            3, 2, width_ratios=(span[0], span[1]), height_ratios=(span[2], span[1], 0.1)
        )
        self.axes = {
            "side": fig.add_subplot(grid[0, 0]),
            "front": fig.add_subplot(grid[0, 1]),
            "top": fig.add_subplot(grid[1, 0]),
            "time": fig.add_subplot(grid[2, :]),
        }
        self._legend_ax = fig.add_subplot(grid[1, 1])
        self.artists: dict[tuple[str, str], Any] = {}
        self._limits()
        self._background(terrain, footholds)
        for view in VIEWS:
            self._robot_artists(view)
        self._time_bar()
        self._legend()
        self._title = fig.suptitle(title, fontsize=10)
        self.update(0)
        # Lay the figure out once, then keep the axes where they are, and draw everything
        # that does not move once (blitting): a frame redraws only the moving artists.
        for art in self._moving():
            art.set_animated(True)
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        self._canvas = FigureCanvasAgg(fig)  # draws off screen; no pyplot, no backend switch
        self._canvas.draw()
        fig.set_layout_engine("none")
        self._canvas.draw()
        self._background_image = self._canvas.copy_from_bbox(fig.bbox)

    # -- static parts -------------------------------------------------------------------------

    def _bounds(self, footholds: Sequence[tuple[str, Sequence[float]]]) -> None:
        pts = [self.skeleton.points_m.reshape(-1, 3)]
        pts += [box.reshape(-1, 3) for box in self.skeleton.boxes_m.values()]
        if footholds:
            pts.append(np.array([p for _, p in footholds], dtype=float))
        allpts = np.vstack(pts)
        lo, hi = allpts.min(axis=0) - 0.04, allpts.max(axis=0) + 0.04
        lo[2] = min(lo[2], float(np.min(self.report.sole_position_m[..., 2])) - 0.03)
        self.lo, self.hi = lo, hi

    def _limits(self) -> None:
        lo, hi = self.lo, self.hi
        for view, (h, v) in VIEWS.items():
            ax = self.axes[view]
            ax.set_xlim(lo[h], hi[h])
            ax.set_ylim(lo[v], hi[v])
            ax.set_aspect("equal", adjustable="box")
            ax.set_xlabel(_LABELS[h], fontsize=8)
            ax.set_ylabel(_LABELS[v], fontsize=8)
            ax.tick_params(labelsize=7)
            ax.set_title(f"{view} view", fontsize=9)

    def _background(
        self, terrain: TerrainLike | None, footholds: Sequence[tuple[str, Sequence[float]]]
    ) -> None:
        y_mid = float(np.mean(self.skeleton.com_m[:, 1]))
        xs = np.linspace(self.lo[0], self.hi[0], 300)
        self._terrain = terrain
        zs = self._height(xs, np.full_like(xs, y_mid))
        bottom = self.lo[2] - 0.05
        self.axes["side"].fill_between(xs, zs, bottom, color="0.85", lw=0)
        self.axes["side"].plot(xs, zs, color="0.4", lw=1)
        ys = np.linspace(self.lo[1] - 0.2, self.hi[1] + 0.2, 100)
        (self._front_ground,) = self.axes["front"].plot(ys, np.zeros_like(ys), color="0.4", lw=1)
        self._front_ys = ys
        for side, pos in footholds:
            colour = FOOT_COLOURS[side]
            for view, (h, v) in VIEWS.items():
                self.axes[view].plot(
                    pos[h], pos[v], "o" if view == "top" else "^", mfc="none", mec=colour,
                    ms=6, mew=1.2, zorder=2,
                )  # fmt: skip

    def _height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        if self._terrain is None:
            return np.zeros_like(x)
        return np.asarray(self._terrain.height(x, y), dtype=float)

    def _robot_artists(self, view: str) -> None:
        ax = self.axes[view]
        art = self.artists
        art[view, "boxes"] = ax.plot([], [], color="0.35", lw=1.0, zorder=4)[0]
        art[view, "links"] = ax.plot([], [], color="k", lw=1.6, marker="o", ms=2, zorder=5)[0]
        for i, foot in enumerate(FEET):
            colour = FOOT_COLOURS[foot]
            art[view, f"foot_{foot}"] = ax.plot([], [], color=colour, lw=1.6, zorder=6)[0]
            art[view, f"sole_{foot}"] = ax.plot([], [], "s", color=colour, ms=4, zorder=7)[0]
            if view != "top":
                cone = Polygon(np.zeros((3, 2)), closed=True, alpha=0.35, lw=0, zorder=3)
                art[view, f"cone_{foot}"] = ax.add_patch(cone)
            art[view, f"force_{foot}"] = ax.plot(
                [], [], color=colour, lw=2.2, marker=">" if i == 0 else "<", ms=0, zorder=8
            )[0]
        art[view, "com"] = ax.plot(
            [], [], "o", mfc="w", mec="k", mew=1.5, ms=7, zorder=9, label="COM"
        )[0]

    def _time_bar(self) -> None:
        ax, report = self.axes["time"], self.report
        t = report.times_s
        for row, foot in enumerate(FEET):
            on = report.contacts[:, row].astype(float)
            ax.fill_between(t, row, row + on * 0.8, step="mid", color=FOOT_COLOURS[foot], lw=0)
        ax.set_xlim(t[0], t[-1])
        ax.set_ylim(-0.1, 1.9)
        ax.set_yticks([0.4, 1.4], ["left", "right"], fontsize=7)
        ax.set_xlabel("t (s); bars: foot on the ground", fontsize=8)
        ax.tick_params(labelsize=7)
        self._cursor = ax.axvline(t[0], color="k", lw=2)

    def _legend(self) -> None:
        ax = self._legend_ax
        ax.axis("off")
        handles = [
            Line2D(
                [], [], color=FOOT_COLOURS["left"], lw=2, label="left foot, its force at the CoP"
            ),
            Line2D(
                [], [], color=FOOT_COLOURS["right"], lw=2, label="right foot, its force at the CoP"
            ),
            Line2D([], [], ls="", marker="^", mfc="none", mec="0.3", label="planned foothold"),
            Line2D([], [], ls="", marker="o", mfc="w", mec="k", mew=1.5, label="COM"),
        ]
        ax.legend(handles=handles, loc="upper center", fontsize=7, frameon=False)
        from matplotlib.cm import ScalarMappable

        cax = ax.inset_axes((0.08, 0.22, 0.84, 0.07))
        bar = self.figure.colorbar(
            ScalarMappable(self.norm, self.cmap), cax=cax, orientation="horizontal"
        )
        bar.set_label("cone colour: utilisation\n|f_t| / (mu f_n), 1 = slip", fontsize=7)
        bar.ax.tick_params(labelsize=6)

    # -- per frame ----------------------------------------------------------------------------

    def _moving(self) -> list[Any]:
        return [*self.artists.values(), self._cursor, self._front_ground, self._title]

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return int(self.skeleton.samples.size)

    def update(self, frame: int) -> None:
        """Move every artist to ``frame`` (an index into the skeleton's samples)."""
        sk, rep = self.skeleton, self.report
        k = int(sk.samples[frame])
        points = sk.points_m[frame]
        links = _polyline(points, sk.segments)
        boxes = np.vstack(
            [_polyline(sk.boxes_m[name][frame], _BOX_EDGES) for name in ("torso", "head")]
        )
        for view, (h, v) in VIEWS.items():
            art = self.artists
            art[view, "links"].set_data(links[:, h], links[:, v])
            art[view, "boxes"].set_data(boxes[:, h], boxes[:, v])
            art[view, "com"].set_data([sk.com_m[frame, h]], [sk.com_m[frame, v]])
            for i, foot in enumerate(FEET):
                outline = _polyline(sk.boxes_m[f"{foot}_foot"][frame], _BOX_EDGES)
                art[view, f"foot_{foot}"].set_data(outline[:, h], outline[:, v])
                sole = sk.sole_position_m[frame, i]
                art[view, f"sole_{foot}"].set_data([sole[h]], [sole[v]])
                loaded = bool(rep.contacts[k, i]) and np.isfinite(rep.utilisation[k, i])
                # the force acts at the centre of pressure (the sole point in the leg model)
                base = sole if rep.cop_m is None or not loaded else rep.cop_m[k, i]
                force = rep.force_n[k, i] * self.force_scale if loaded else np.zeros(3)
                tip = base + force
                art[view, f"force_{foot}"].set_data([base[h], tip[h]], [base[v], tip[v]])
                art[view, f"force_{foot}"].set_visible(loaded)
                if view != "top":
                    cone = art[view, f"cone_{foot}"]
                    cone.set_visible(loaded)
                    if loaded:
                        mu = float(rep.mu[k, i])
                        cone.set_xy(_cone(base, rep.normal[k, i], mu, (h, v), 0.1))
                        cone.set_facecolor(self.cmap(self.norm(float(rep.utilisation[k, i]))))
        x = float(sk.com_m[frame, 0])
        self._front_ground.set_ydata(self._height(np.full_like(self._front_ys, x), self._front_ys))
        self._cursor.set_xdata([sk.times_s[frame]] * 2)
        util = rep.utilisation[k]
        worst = float(np.nanmax(util)) if np.any(np.isfinite(util)) else float("nan")
        self._title.set_text(
            f"{self.title}\nt = {sk.times_s[frame]:.2f} s, largest utilisation {worst:.2f}"
        )

    def frame_rgba(self, frame: int) -> np.ndarray:
        """The picture of ``frame`` (H, W, 4) uint8: the still background and the moved
        artists drawn over it."""
        self.update(frame)
        canvas = self._canvas
        canvas.restore_region(self._background_image)
        for art in self._moving():
            if art.get_visible():
                art.axes.draw_artist(art) if art.axes is not None else self.figure.draw_artist(art)
        return np.asarray(canvas.buffer_rgba()).copy()

    def save(self, path: str | Path, *, fps: float) -> Path:
        """Write every frame to ``path``: ``.gif`` (pillow), or ``.mp4`` where matplotlib
        finds an ffmpeg writer.

        Raises:
            ParameterError: Another suffix, or ``.mp4`` without an ffmpeg writer installed.
        """
        from matplotlib import animation

        from slipplan.errors import ParameterError

        path = Path(path)
        suffix = path.suffix.lower()
        mp4 = animation.writers.is_available("ffmpeg")
        if suffix == ".gif":
            frames = [_to_palette(self.frame_rgba(k)) for k in range(self.n_frames)]
            frames[0].save(
                path, save_all=True, append_images=frames[1:], loop=0,
                duration=round(1000.0 / fps), optimize=True,
            )  # fmt: skip
        elif suffix == ".mp4" and mp4:
            writer = animation.FFMpegWriter(fps=fps)  # type: ignore[arg-type]  # ffmpeg: any rate
            for art in self._moving():  # the writer draws whole figures
                art.set_animated(False)
            with writer.saving(self.figure, str(path), dpi=self.dpi):
                for k in range(self.n_frames):
                    self.update(k)
                    writer.grab_frame()
        else:
            valid = "a name ending in .gif" + (" or .mp4" if mp4 else "")
            raise ParameterError("animation file", str(path), valid)
        return path
