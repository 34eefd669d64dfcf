"""Animation of one steady run, as in the paper's multimedia material (Sec. III-C4).

Three panels: a side view (x along the flap, z up) with the flap midline bent by the
shape function of eq. (1) (``physics.beam.deflection_at``), its magnet, the wall and the
rotor seen edge-on at x = lambda; an end view (y-z plane) of the rotor turning about x
with its N_m magnets (arrows: dipole directions) and the flap magnet above it; and a
time trace of z - z0 and the four forces with a moving cursor.

``animate(result, "flap.gif")`` writes a GIF (Pillow) or, when ``ffmpeg`` is on the
PATH, an ``.mp4``. Headless (Agg backend).
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np

from ..errors import MagswimError
from ..physics.beam import deflection_at
from .style import COLORS, RC, plt

MM = 1e3


class AnimationError(MagswimError, ValueError):
    """Bad animation arguments (output type, frame count, ...)."""


def check_animation_args(out, frames: int, periods: int, fps: int) -> None:
    """Raise :class:`AnimationError` naming the argument when an option is out of range."""
    suffix = Path(out).suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise AnimationError(f"--out: must be a .gif or .mp4 file; instead received {str(out)!r}")
    if suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise AnimationError(f"--out: an .mp4 needs ffmpeg on the PATH, which was not found; instead received {str(out)!r}. "
                             "Write a .gif instead")
    for name, v, lo, hi in (("--frames", frames, 2, 5000), ("--periods", periods, 1, 100), ("--fps", fps, 1, 120)):
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise AnimationError(f"{name}: must be an integer from {lo} to {hi}; instead received {v!r}")


def animation_frames(result, frames: int = 90, periods: int = 2) -> dict[str, np.ndarray]:
    """The state at each frame time (SI): ``t``, ``z``, ``phase`` and the forces.

    The steady cycle of the result is repeated to span ``periods`` flapping periods;
    the rotor phase keeps turning at omega.
    """
    ts = result.timeseries
    t = ts["time"].values
    span = t[-1] - t[0]
    d = result.design
    tau = d.derived.tau_m
    tf = np.linspace(0.0, periods * tau, frames, endpoint=False)
    local = t[0] + np.mod(tf, span)
    out = {"t": tf, "phase": ts["phase"].values[0] + d.derived.omega * tf}
    for k in ("z", "deflection", "F_m", "F_e", "F_f", "F_c"):
        out[k] = np.interp(local, t, ts[k].values)
    return out


def animate(result, path: str | Path, frames: int = 90, periods: int = 2, fps: int = 20, dpi: int = 90) -> Path:
    """Write the animation of ``result`` (a steady :class:`magswim.SimulationResult`) to ``path``.

    ``frames``: total frames, spread evenly over ``periods`` flapping periods tau_m.
    """
    from matplotlib import animation as manim
    from matplotlib.patches import Circle, FancyArrow, Rectangle

    path = Path(path)
    check_animation_args(path, frames, periods, fps)
    if not result.timeseries.sizes:
        raise AnimationError(f"result: must hold a steady time series; instead its status is {result.status!r} ({result.message})")
    d = result.design
    der = d.derived
    st = animation_frames(result, frames, periods)
    lam, length, z0 = der.magnet_position, d.flap.length, der.rest_position
    a, mt, rm = d.magnets.length, d.magnets.thickness, der.magnet_radius
    R = d.rotor.diameter / 2
    nm = d.rotor.n_magnets
    signs = np.asarray(der.rotor_signs, float)
    xs = np.linspace(0.0, length, 60)

    with plt.rc_context({**RC, "axes.grid": False}):
        fig = plt.figure(figsize=(9.0, 6.4))
        gs = fig.add_gridspec(2, 2, height_ratios=(1.5, 1.0), width_ratios=(1.7, 1.0), hspace=0.45)
        side, end, trace = fig.add_subplot(gs[0, 0]), fig.add_subplot(gs[0, 1]), fig.add_subplot(gs[1, :])
        zmax = max(float(st["z"].max()), z0) + 3e-3
        wall_z = z0 - mt / 2
        # ------------------------------------------------------------ side view
        side.set_aspect("equal")
        side.set_xlim(-2, (length + 3e-3) * MM)
        side.set_ylim(-(rm + mt) * MM - 1, zmax * MM)
        side.set_xlabel("x along the flap [mm]")
        side.set_ylabel("z [mm]")
        side.set_title("side view")
        side.axhspan(wall_z * MM - 0.6, wall_z * MM, color="0.85", zorder=0)
        side.axhline(wall_z * MM, color="0.3", lw=1.2, label="wall")
        side.add_patch(Rectangle(((lam - d.rotor.thickness / 2) * MM, -R * MM), d.rotor.thickness * MM, 2 * R * MM,
                                 fc="0.92", ec="0.4", zorder=1))
        side.plot([-2, 0], [z0 * MM, z0 * MM], color="0.2", lw=4, solid_capstyle="butt")  # clamp
        (flap_line,) = side.plot([], [], color="#8c6d31", lw=3.5, solid_capstyle="round", label="flap, eq. (1)")
        flap_mag = Rectangle((0, 0), a * MM, mt * MM, fc=COLORS["paper"], ec="k", lw=0.6, zorder=4, label="flap magnet")
        side.add_patch(flap_mag)
        rotor_side = [Rectangle((0, 0), a * MM, mt * MM, fc=COLORS["model"], ec="k", lw=0.5, zorder=3) for _ in range(nm)]
        for p in rotor_side:
            side.add_patch(p)
        side.legend(loc="lower left", fontsize=6.5, framealpha=0.9)
        # ------------------------------------------------------------ end view
        end.set_aspect("equal")
        lim = (rm + mt) * MM + 1
        end.set_xlim(-max(lim, d.flap.width / 2 * MM + 1), max(lim, d.flap.width / 2 * MM + 1))
        end.set_ylim(-lim, zmax * MM)
        end.set_xlabel("y [mm]")
        end.set_ylabel("z [mm]")
        end.set_title("end view: rotor turning about x")
        end.axhspan(wall_z * MM - 0.6, wall_z * MM, color="0.85", zorder=0)
        end.axhline(wall_z * MM, color="0.3", lw=1.2)
        end.add_patch(Circle((0, 0), R * MM, fc="0.92", ec="0.4", zorder=1))
        end.plot([0], [0], "k+", ms=6)
        rotor_end = [Rectangle((0, 0), a * MM, mt * MM, fc=COLORS["model"], ec="k", lw=0.5, zorder=3) for _ in range(nm)]
        for p in rotor_end:
            end.add_patch(p)
        flap_sec = Rectangle((0, 0), d.flap.width * MM, d.flap.thickness * MM, fc="#c7a76c", ec="#8c6d31", zorder=2)
        end.add_patch(flap_sec)
        flap_mag_end = Rectangle((0, 0), d.magnets.width * MM, mt * MM, fc=COLORS["paper"], ec="k", lw=0.6, zorder=4)
        end.add_patch(flap_mag_end)
        arrows: list = []
        # ------------------------------------------------------------ time trace
        tms = st["t"] * MM
        trace.plot(tms, st["deflection"] * MM, color=COLORS["z"], lw=1.8, label="z - z0 [mm]")
        trace.set_ylabel("z - z0 [mm]", color=COLORS["z"])
        trace.set_xlabel("time [ms]")
        trace.set_xlim(tms[0], tms[-1] + (tms[1] - tms[0]))
        tf = trace.twinx()
        for k in ("F_m", "F_e", "F_f", "F_c"):
            tf.plot(tms, st[k] * MM, color=COLORS[k], lw=1.0, alpha=0.8, label=f"{k} [mN]")
        tf.set_ylabel("force [mN]")
        h1, l1 = trace.get_legend_handles_labels()
        h2, l2 = tf.get_legend_handles_labels()
        trace.legend(h1 + h2, l1 + l2, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=5, fontsize=7, frameon=False)
        cursor = trace.axvline(tms[0], color="k", lw=1.0)
        title = fig.suptitle("")

        def place(rect, cx, cz, w, h, angle_deg=0.0):
            rect.set_width(w)
            rect.set_height(h)
            rect.set_xy((cx - w / 2, cz - h / 2))
            if angle_deg:
                from matplotlib.transforms import Affine2D

                rect.set_transform(Affine2D().rotate_deg_around(cx, cz, angle_deg) + rect.axes.transData)

        def draw(i):
            z, ph = st["z"][i], st["phase"][i]
            dz = z - z0
            zeta = np.array([deflection_at(float(x), float(dz), lam) for x in xs])
            flap_line.set_data(xs * MM, (z0 + zeta) * MM)
            place(flap_mag, lam * MM, z * MM, a * MM, mt * MM)
            for p in arrows:
                p.remove()
            arrows.clear()
            for k in range(nm):
                ang = ph + 2 * math.pi * k / nm
                y, zk = -rm * math.sin(ang), rm * math.cos(ang)
                near = y <= 0
                rs = rotor_side[k]
                place(rs, lam * MM, zk * MM, d.magnets.width * MM,
                      mt * MM * abs(math.cos(ang)) + a * MM * abs(math.sin(ang)))
                rs.set_alpha(1.0 if near else 0.35)
                place(rotor_end[k], y * MM, zk * MM, a * MM, mt * MM, math.degrees(ang))
                ux, uz = -math.sin(ang) * signs[k], math.cos(ang) * signs[k]
                arrows.append(end.add_patch(FancyArrow((y - 0.6 * mt * ux) * MM, (zk - 0.6 * mt * uz) * MM,
                                                       1.2 * mt * ux * MM, 1.2 * mt * uz * MM, width=0.12,
                                                       head_width=0.45, head_length=0.4, color="w", zorder=5,
                                                       length_includes_head=True)))
            place(flap_sec, 0.0, z * MM, d.flap.width * MM, d.flap.thickness * MM)
            place(flap_mag_end, 0.0, z * MM, d.magnets.width * MM, mt * MM)
            arrows.append(end.add_patch(FancyArrow(0, (z + 0.6 * mt * der.flap_sign) * MM, 0, -1.2 * mt * der.flap_sign * MM,
                                                   width=0.12, head_width=0.45, head_length=0.4, color="w", zorder=5,
                                                   length_includes_head=True)))
            cursor.set_xdata([tms[i], tms[i]])
            title.set_text(f"{d.name}: f = {d.drive.frequency:g} Hz, t = {tms[i]:6.1f} ms, z - z0 = {dz * MM:5.2f} mm")
            return []

        dynamic = [flap_line, flap_mag, *rotor_side, *rotor_end, flap_sec, flap_mag_end, cursor, title]
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.suffix.lower() == ".mp4":  # ffmpeg: let matplotlib.animation drive the frames
            anim = manim.FuncAnimation(fig, draw, frames=frames, blit=False)
            anim.save(str(path), writer=manim.FFMpegWriter(fps=fps), dpi=dpi)
        else:  # GIF: draw the still parts once, blit the moving ones (fast), write with Pillow
            from PIL import Image

            fig.set_dpi(dpi)
            for art in dynamic:
                art.set_animated(True)
            canvas = fig.canvas
            canvas.draw()
            background = canvas.copy_from_bbox(fig.bbox)
            images = []
            for i in range(frames):
                canvas.restore_region(background)
                draw(i)
                for art in dynamic + arrows:
                    art.set_animated(True)
                    fig.draw_artist(art)
                images.append(Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3].copy()))
            pal = [im.quantize(colors=128, method=Image.Quantize.MEDIANCUT) for im in images]
            pal[0].save(path, save_all=True, append_images=pal[1:], duration=int(round(1000 / fps)), loop=0,
                        optimize=False, disposal=1)
        plt.close(fig)
    return path


__all__ = ["AnimationError", "animate", "animation_frames", "check_animation_args"]
