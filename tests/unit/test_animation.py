"""The animation: frames are written (GIF via Pillow), the state follows the run, bad options are refused."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from magswim import load_design, save_design, simulate
from magswim.viz.animation import AnimationError, animate, animation_frames, check_animation_args

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "paper-prototype.toml"


@pytest.fixture(scope="module")
def run2hz():
    d = load_design(EXAMPLE).with_changes({"solver.samples_per_period": 64, "solver.rtol": 1e-6})
    return simulate(d, frequency=2.0)


def test_gif_has_the_expected_frames(run2hz, tmp_path):
    from PIL import Image

    out = animate(run2hz, tmp_path / "flap.gif", frames=12, periods=1, fps=10, dpi=50)
    with Image.open(out) as im:
        assert im.n_frames == 12
        im.seek(0)
        first = np.asarray(im.convert("RGB"))
        im.seek(6)
        middle = np.asarray(im.convert("RGB"))
    assert not np.array_equal(first, middle)  # something moves


def test_frames_follow_the_run(run2hz):
    st = animation_frames(run2hz, frames=40, periods=2)
    d = run2hz.design
    tau = d.derived.tau_m
    assert st["t"][-1] < 2 * tau and len(st["t"]) == 40
    # the rotor turns at omega: a quarter turn per flapping period for N_m = 4
    np.testing.assert_allclose(np.diff(st["phase"]), d.derived.omega * np.diff(st["t"]))
    # the steady cycle repeats: frame i and frame i + 20 (one period later) show the same flap
    np.testing.assert_allclose(st["z"][:20], st["z"][20:], rtol=1e-9)
    assert (st["z"] >= d.derived.rest_position - d.derived.penetration_tolerance * 1.01).all()


def test_the_2hz_rebound_is_in_the_trace(run2hz):
    """Sec. III-C4: at 2 Hz the flap rebounds after its top configuration (two maxima per period),
    at 4 Hz it does not."""
    def maxima(res):
        z = res.timeseries["deflection"].values
        top = z.max()
        inner = (z[1:-1] > z[:-2]) & (z[1:-1] >= z[2:]) & (z[1:-1] > 0.3 * top)
        return int(inner.sum())

    assert maxima(run2hz) >= 2
    r4 = simulate(run2hz.design, frequency=4.0)
    assert maxima(r4) == 1


@pytest.mark.parametrize("args, words", [
    (("x.png", 10, 1, 10), ".gif or .mp4"),
    (("x.gif", 1, 1, 10), "--frames"),
    (("x.gif", 10, 0, 10), "--periods"),
    (("x.gif", 10, 1, 0), "--fps"),
])
def test_bad_options(args, words):
    with pytest.raises(AnimationError, match=words):
        check_animation_args(*args)


@pytest.mark.skipif(shutil.which("ffmpeg") is not None, reason="ffmpeg present")
def test_mp4_without_ffmpeg_says_so():
    with pytest.raises(AnimationError, match="ffmpeg"):
        check_animation_args("x.mp4", 10, 1, 10)


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="needs ffmpeg")
def test_mp4_with_ffmpeg(run2hz, tmp_path):
    out = animate(run2hz, tmp_path / "flap.mp4", frames=8, periods=1, fps=8, dpi=50)
    assert out.stat().st_size > 0


def test_cli_animate(tmp_path):
    from typer.testing import CliRunner

    from PIL import Image

    from magswim.cli import app

    design = tmp_path / "d.toml"
    save_design(load_design(EXAMPLE).with_changes({"solver.samples_per_period": 32, "solver.rtol": 1e-6}), design)
    out = tmp_path / "a.gif"
    r = CliRunner().invoke(app, ["animate", str(design), "--frequency", "5Hz", "--out", str(out), "--frames", "6", "--periods", "1"])
    assert r.exit_code == 0, r.output
    with Image.open(out) as im:
        assert im.n_frames == 6
    bad = CliRunner().invoke(app, ["animate", str(design), "--out", str(tmp_path / "a.png")])
    assert bad.exit_code == 2 and ".gif" in bad.output
