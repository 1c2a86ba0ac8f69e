"""The README's Python example and budget keys stay true."""

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_readme_opens_with_the_two_commands():
    text = (ROOT / "README.md").read_text()
    first_block = re.search(r"```bash\n(.*?)```", text, re.S).group(1)
    cmds = [ln.split("#")[0].strip() for ln in first_block.strip().splitlines()]
    assert cmds == ["make demo", "make test"]
    ci = (ROOT / ".ci" / "run").read_text()
    assert "\nmake test\n" in ci


def test_readme_python_example_runs():
    text = (ROOT / "README.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    assert len(code.strip().splitlines()) <= 14
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "vision estimate" in r.stdout and "truth" in r.stdout


def test_readme_budget_keys_are_valid_overrides():
    from bctoolkit.core.config import EpisodeConfig, load_config

    cfg = load_config(EpisodeConfig, ROOT / "configs" / "episode.yaml",
                      ["budget.probes=2", "vision.frames=1", "estimator.num_particles=64", "seed=5",
                       "scenario.hole_pose=[0.55, 0.001, 0.2]"])
    assert cfg.budget.probes == 2 and cfg.vision.frames == 1 and cfg.estimator.num_particles == 64
    assert cfg.seed == 5 and cfg.scenario.hole_pose == [0.55, 0.001, 0.2]
