"""The Meshcat view of an episode (``run --meshcat``): headless, on the fake plugins; a slow
test renders the recording of a simulated episode in headless Chromium."""

from __future__ import annotations

import shutil
import subprocess
import urllib.request

import numpy as np
import pytest
from conftest import fake_episode
from typer.testing import CliRunner

from bctoolkit.core.config import EpisodeConfig, load_config, validate
from bctoolkit.experiments.episode import run_episode
from bctoolkit.experiments.meshcat_view import PATHS, MeshcatView, weight_colours


def _fake_run(record: bool = False):
    cfg = validate(EpisodeConfig, fake_episode())
    view = MeshcatView.for_config(cfg)
    if record:
        view.start_recording()
    res = run_episode(cfg, None, observer=view, figures=False)
    return view, res


def test_view_draws_each_step_and_serves_the_page():
    view, res = _fake_run()
    phases = [s["phase"] for s in res.steps]
    assert phases == ["prior", "vision", "vision", "contact", "contact", "contact"]
    m = view.meshcat
    assert view.step == len(phases)
    for k, phase in enumerate(phases):
        assert m.HasPath(f"{PATHS['particles']}/{k}") and m.HasPath(f"{PATHS['estimate']}/{k}")
        assert m.HasPath(f"{PATHS['probe']}/{k}") == (phase == "contact")
    assert m.HasPath(PATHS["truth"]) and not m.HasPath(f"{PATHS['particles']}/{len(phases)}")
    assert not m.HasPath(PATHS["scene"])  # the fake world has no Drake scene
    with urllib.request.urlopen(view.url, timeout=10) as r:
        assert r.status == 200 and b"MeshCat" in r.read()


def test_weight_colours_run_dark_to_yellow():
    c = weight_colours(np.array([0.0, 0.5, 1.0]) * 0.2)
    np.testing.assert_allclose(c[0], [0.267004, 0.004874, 0.329415], atol=1e-6)  # viridis(0)
    np.testing.assert_allclose(c[2], [0.993248, 0.906157, 0.143936], atol=1e-6)  # viridis(1)
    assert c.shape == (3, 3)


def test_recording_is_written_as_html(tmp_path):
    view, _ = _fake_run(record=True)
    out = view.save_recording(tmp_path / "sub" / "episode.html")
    html = out.read_text()
    assert html.startswith("<!DOCTYPE html>") and "animation" in html
    assert not view.recording


def test_cli_run_meshcat_record(tmp_path):
    import yaml

    from bctoolkit.cli import app

    cfg = tmp_path / "fake.yaml"
    cfg.write_text(yaml.safe_dump(fake_episode()))
    out = tmp_path / "view.html"
    r = CliRunner().invoke(app, ["run", str(cfg), "--out", str(tmp_path / "ep"),
                                 "--meshcat-record", str(out)])
    assert r.exit_code == 0, r.output
    assert "meshcat: http://" in r.output and out.is_file() and out.stat().st_size > 10_000


def _screenshot(chromium: str, html, png, tmp_path) -> np.ndarray:
    from matplotlib.image import imread

    subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                    "--no-first-run", "--disable-background-networking",
                    "--disable-component-update", "--disable-sync", "--enable-unsafe-swiftshader",
                    f"--user-data-dir={tmp_path / ('ud-' + png.stem)}", "--window-size=800,600",
                    f"--screenshot={png}", html.as_uri()],
                   check=True, timeout=120, capture_output=True)
    return imread(png)[..., :3]


@pytest.mark.slow
def test_screenshot_of_a_simulated_episode_is_not_blank(tmp_path):
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    assert chromium, "headless Chromium is missing: `make test-slow` installs it (apt chromium)"
    cfg = load_config(EpisodeConfig, "configs/episode.yaml", [
        "estimator.num_particles=64", "vision.frames=1", "budget.probes=1", "insert=false",
        "policy.kind=random"])
    view = MeshcatView.for_config(cfg)
    view.start_recording()
    run_episode(cfg, None, observer=view, figures=False)
    assert view.meshcat.HasPath(f"{PATHS['scene']}/00_iiwa14_visual")
    html = view.save_recording(tmp_path / "episode.html")
    empty = MeshcatView.for_config(cfg)  # the same page and camera, with nothing drawn
    shot = _screenshot(chromium, html, tmp_path / "episode.png", tmp_path)
    blank = _screenshot(chromium, empty.save_recording(tmp_path / "empty.html"),
                        tmp_path / "empty.png", tmp_path)
    assert shot.shape == blank.shape == (600, 800, 3)
    changed = np.mean(np.any(np.abs(shot - blank) > 0.05, axis=-1))
    assert changed > 0.05, f"only {changed:.1%} of the pixels differ from an empty scene"
    orange = (shot[..., 0] > 0.7) & (shot[..., 1] > 0.25) & (shot[..., 1] < 0.6) & (
        shot[..., 2] < 0.25)
    assert orange.mean() > 0.01  # the iiwa's orange links are in view
