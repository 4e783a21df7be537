"""rgb_array frames of the seat: floor, air spring, the two PLAs at their true angle, pressure, a_w strip chart."""

from __future__ import annotations

import numpy as np

from ..params import BAR


class SeatRenderer:
    """Draws one plant of a :class:`~nss_gym.envs.core.SeatCore` with matplotlib (Agg) into an H x W x 3 uint8 array."""

    width_px, height_px = 640, 360

    def __init__(self, cfg):
        import matplotlib

        matplotlib.use("Agg")
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.cfg = cfg
        self.fig = Figure(figsize=(self.width_px / 80, self.height_px / 80), dpi=80)
        self.canvas = FigureCanvasAgg(self.fig)
        self.ax_seat = self.fig.add_axes((0.03, 0.08, 0.45, 0.84))
        self.ax_aw = self.fig.add_axes((0.58, 0.15, 0.39, 0.72))
        self.background = None  # the figure without its moving artists, drawn once by _build

    def _build(self, core) -> None:
        """The figure's artists, made once, and the still background drawn once: each frame moves the artists and
        draws them alone over it (redrawing the whole figure took ~0.17 s a frame)."""
        iso = self.cfg.plant.isolator
        l0 = iso.geometry.joint_distance_m * 1e3
        lim = iso.end_stop.travel_limit_m * 1e3
        ax = self.ax_seat
        ax.set_xlim(-l0 - 30, l0 + 30)
        ax.set_ylim(-70, 140)
        ax.set_aspect("equal")
        ax.axis("off")
        ax.fill_between([-l0 - 30, l0 + 30], -70, -55, color="0.55")  # cabin floor (the seat's frame)
        ax.plot([-l0, -l0], [-55, 0], color="0.3", lw=3)  # PLA body mounts
        ax.plot([l0, l0], [-55, 0], color="0.3", lw=3)
        ax.plot([-100, 100], [lim, lim], "k--", lw=0.8)
        ax.plot([-100, 100], [-lim, -lim], "k--", lw=0.8)
        self.spring = self._rect(-30, -55, 60, 50, "#6b8fb5")  # air spring, from the floor to the seat
        self.spring.set_alpha(0.8)
        ax.add_patch(self.spring)
        # PLAs from the frame joint (+-L0, 0) to the seat joint (0, z_s): their true angle
        self.plas = [ax.plot([side * l0, 0], [0, 0], lw=6, solid_capstyle="round")[0] for side in (-1, 1)]
        self.seat = self._rect(-80, 0, 160, 30, "#444444")
        ax.add_patch(self.seat)
        self.state_text = ax.text(-l0 - 25, 125, "", fontsize=9)
        self.scene_text = ax.text(-l0 - 25, 108, "", fontsize=9)
        a = self.ax_aw
        self.t = (np.arange(core.trace.shape[1]) - core.trace.shape[1]) / 50.0
        (self.aw_line,) = a.plot(self.t, np.zeros_like(self.t), lw=1, color="#b5483b")
        a.set_xlim(self.t[0], 0)
        a.set_ylim(-3, 3)
        a.set_xlabel("t [s]", fontsize=8)
        a.set_ylabel("a_w [m/s^2]", fontsize=8)
        a.set_title("Wk-weighted seat acceleration", fontsize=9)
        a.tick_params(labelsize=7)
        a.grid(alpha=0.3)
        self.l0 = l0
        self.moving = [self.spring, *self.plas, self.seat, self.state_text, self.scene_text, self.aw_line]
        for artist in self.moving:  # drawn over a saved background (blitting), not with the figure
            artist.set_animated(True)
        self.canvas.draw()
        self.background = self.canvas.copy_from_bbox(self.fig.bbox)

    def draw(self, core, i: int) -> np.ndarray:
        from ..sim import seat_travel

        if self.background is None:  # the first frame: the artists and the still background
            self._build(core)
        zs = float(seat_travel(core.x[i : i + 1], core.plant.car)[0][0]) * 1e3
        p_bar = core.pressure[i] / BAR
        self.spring.set_height(zs - 5 + 55)
        shade = min(1.0, max(0.0, (p_bar - 1.0) / (self.cfg.max_pressure_bar - 1.0)))
        for side, line in zip((-1, 1), self.plas, strict=True):
            line.set_data([side * self.l0, 0], [0, zs])
            line.set_color((0.8 * shade + 0.2, 0.2, 0.2))
        self.seat.set_y(zs)
        sc = core.scenario[i]
        self.state_text.set_text(f"z_s = {zs:+6.1f} mm   P_PLA = {p_bar:4.2f} bar abs")
        self.scene_text.set_text(
            f"road {sc.get('road_class', '?')}, {sc.get('speed_kmh', 0):.0f} km/h, "
            f"{sc.get('mass_kg', 0):.0f} kg, t = {core.steps[i] / self.cfg.control_hz:5.2f} s"
        )
        self.aw_line.set_ydata(core.trace[i])
        self.canvas.restore_region(self.background)
        for artist in self.moving:
            artist.axes.draw_artist(artist)
        rgba = np.asarray(self.canvas.buffer_rgba())
        return np.array(rgba[:, :, :3], dtype=np.uint8)

    @staticmethod
    def _rect(x, y, w, h, color):
        from matplotlib.patches import Rectangle

        return Rectangle((x, y), w, h, color=color)

    def close(self) -> None:
        self.fig.clear()
