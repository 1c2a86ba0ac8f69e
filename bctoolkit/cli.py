"""The ``bctoolkit`` command line. Heavy imports happen inside commands, so ``--help`` is fast."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="BayesContact toolkit: pose estimation from depth + F/T contact, baselines, ablations.",
    pretty_exceptions_enable=False,
)

SetOpt = Annotated[list[str] | None, typer.Option(
    "--set", help="Override a config key: --set a.b=VALUE (VALUE parsed as YAML); repeatable.")]
KIND_HELP = ("Plugin kind (estimator, likelihood, renderer, contact_model, policy, geometry, "
             "adapter, executor); all when omitted.")
RUN_CONFIG_HELP = ("Episode YAML (e.g. configs/episode.yaml), or a scripted-probe YAML with a "
                   "top-level `script:` key.")


def _fail(msg: str, code: int = 1):
    """Print ``error: msg`` as one line on stderr (a multi-line message is joined with "; ")
    and exit with ``code``."""
    lines = [ln.strip() for ln in str(msg).splitlines() if ln.strip()]
    head, rest = (lines[0], lines[1:]) if lines else ("(no message)", [])
    sep = " " if head.endswith(":") else "; "
    typer.echo(f"error: {head}{sep if rest else ''}{'; '.join(rest)}", err=True)
    raise typer.Exit(code)


def _guard(fn, *args, **kwargs):
    """Run fn, turning bctoolkit's own errors into a one-line message and exit code 1."""
    from bctoolkit.core.errors import BctoolkitError

    try:
        return fn(*args, **kwargs)
    except BctoolkitError as e:
        _fail(str(e))


@app.command("list")
def list_plugins(kind: Annotated[str | None, typer.Argument(help=KIND_HELP)] = None):
    """List registered plugins by kind, with a one-line description each."""
    from bctoolkit.core import registry

    def show():
        kinds = registry.KINDS if kind is None else (kind,)
        for k in kinds:
            ents = registry.entries(k)
            typer.echo(f"{k}:")
            if not ents:
                typer.echo("  (none registered)")
            for e in ents:
                src = "" if e.source == "builtin" else f"  [{e.source}]"
                typer.echo(f"  {e.name:<18} {e.description}{src}")

    _guard(show)


@app.command("run")
def run(config: Annotated[Path, typer.Argument(help=RUN_CONFIG_HELP)],
        set_: SetOpt = None,
        out: Annotated[Path | None, typer.Option(
            "--out", help="Output directory (default: runs/<name>-<timestamp>). A directory "
                          "that already holds an episode's outputs is refused unless --force."
        )] = None,
        force: Annotated[bool, typer.Option(
            "--force", help="Overwrite the episode outputs already in the --out directory.")
        ] = False,
        meshcat: Annotated[bool, typer.Option(
            "--meshcat", help="Show the scene, the particle cloud, the probe, the estimate and "
                              "the truth in Drake's Meshcat (http://localhost:7000), per step.")
        ] = False,
        meshcat_record: Annotated[Path | None, typer.Option(
            "--meshcat-record", help="Save the Meshcat animation of the episode as a "
                                     "self-contained HTML file (implies --meshcat).")] = None,
        preset: Annotated[Path | None, typer.Option(
            "--preset", help="Preset YAML layered over CONFIG before --set, e.g. "
                             "configs/presets/paper.yaml (the paper as written).")] = None,
        ):
    """Run one episode (vision phase, probing, insertion) and write its results and recording.

    Override budgets with e.g. --set budget.probes=5 --set vision.frames=2
    --set estimator.num_particles=500 --set seed=3 --set 'scenario.hole_pose=[0.55, 0.0, 0.3]'.
    On a recording (scenario.world.kind rosbag or replay) the episode is open-loop: the
    recorded probes, in order (policy.kind=recorded).
    """
    from bctoolkit.core.config import EpisodeConfig, load_config, load_yaml

    overrides = set_ or []
    if preset is not None:
        from bctoolkit.experiments.presets import load_preset, preset_overrides

        overrides = preset_overrides(_guard(load_preset, preset)) + list(overrides)
    data = _guard(load_yaml, config)
    if "script" in data:  # scripted probes on the world, before/without an estimator
        from bctoolkit.experiments.episode import prepare_out_dir
        from bctoolkit.sim import scripted

        if out is not None:
            _guard(prepare_out_dir, out, force)
        path = _guard(scripted.run_scripted, config, overrides, out)
        typer.echo(f"recording written to {path}")
        return
    cfg = _guard(load_config, EpisodeConfig, config, overrides)  # fail fast, readably
    from bctoolkit.experiments import episode
    from bctoolkit.experiments.export_bag import open_loop_overrides

    extra = _guard(open_loop_overrides, cfg)
    if extra:
        typer.echo(f"open-loop playback of {cfg.scenario.world.path}: {' '.join(extra)}",
                   err=True)
    view = _meshcat_view(cfg, meshcat_record) if meshcat or meshcat_record else None
    try:
        _guard(episode.cli_run, config, overrides + extra, out, force, observer=view)
    finally:
        if view is not None and meshcat_record is not None:
            typer.echo(f"meshcat recording written to {view.save_recording(meshcat_record)}")
    if meshcat and sys.stdin.isatty():  # the view lives as long as this process
        input(f"meshcat: the view stays at {view.url}; press Enter to exit ")


def _meshcat_view(cfg, record: Path | None):
    """A Meshcat view of episode ``cfg`` (recording when ``record``); prints its URL."""
    from bctoolkit.experiments.meshcat_view import MeshcatView

    view = _guard(MeshcatView.for_config, cfg)
    typer.echo(f"meshcat: {view.url}", err=True)
    if record is not None:
        view.start_recording()
    return view


@app.command("export-bag")
def export_bag(
        config: Annotated[Path | None, typer.Argument(
            help="Episode YAML to simulate (e.g. configs/episode.yaml); omit with --recording."
        )] = None,
        out: Annotated[Path, typer.Option(
            "--out", help="The bag to write (a new directory: metadata.yaml + .mcap/.db3).")
        ] = Path("episode_bag"),
        recording: Annotated[Path | None, typer.Option(
            "--recording", help="Export this HDF5 recording instead of simulating an episode.")
        ] = None,
        set_: SetOpt = None,
        storage: Annotated[str, typer.Option(
            "--storage", help="Bag storage: mcap | sqlite3.")] = "mcap",
        depth_encoding: Annotated[str, typer.Option(
            "--depth-encoding", help="Depth images: 32FC1 (m) | 64FC1 (m, lossless) | 16UC1 "
                                     "(mm).")] = "32FC1",
        episode_out: Annotated[Path | None, typer.Option(
            "--episode-out", help="Keep the simulated episode's outputs here.")] = None,
        ):
    """Write an episode of the simulated world (or an HDF5 recording) as a ROS 2 bag with the
    topics the `rosbag` adapter reads (configs/README.md): a template for your own robot."""
    from bctoolkit.core.errors import ConfigError
    from bctoolkit.experiments import export_bag as eb

    if storage not in ("mcap", "sqlite3"):
        _fail(f"--storage {storage!r}: expected mcap or sqlite3")
    if depth_encoding not in ("32FC1", "64FC1", "16UC1"):
        _fail(f"--depth-encoding {depth_encoding!r}: expected 32FC1, 64FC1 or 16UC1")
    kw = {"storage": storage, "depth_encoding": depth_encoding}
    if (config is None) == (recording is None):
        _fail(str(ConfigError("export-bag: give an episode CONFIG to simulate or --recording "
                              "FILE.h5, not both or neither")))
    if recording is not None:
        path = _guard(eb.export_recording_bag, recording, out, **kw)
    else:
        path, _ = _guard(eb.export_episode_bag, config, set_ or [], out, episode_out,
                         lambda s: typer.echo("  " + s, err=True), **kw)
    typer.echo(f"bag written to {path}")


@app.command("ablate")
def ablate(config: Annotated[Path, typer.Argument(help="Sweep YAML (e.g. configs/demo.yaml).")],
           set_: SetOpt = None,
           out: Annotated[Path | None, typer.Option(
               "--out", help="Sweep directory (results.jsonl, report).")] = None,
           executor: Annotated[str | None, typer.Option(
               "--executor", help="local | ray (overrides the config).")] = None,
           address: Annotated[str | None, typer.Option(
               "--address", help="Ray cluster address to join.")] = None,
           workers: Annotated[int | None, typer.Option(
               "--workers", help="Parallel episodes (local executor).")] = None,
           ):
    """Run a resumable sweep of episodes and write the report."""
    from bctoolkit.experiments import ablation

    _guard(ablation.cli_ablate, config, set_ or [], out, executor, address, workers)


@app.command("report")
def report(directory: Annotated[Path, typer.Argument(
        help="Sweep directory holding results.jsonl (or its archive results.jsonl.xz).")],
           holdout: Annotated[list[Path] | None, typer.Option(
               "--holdout", help="A tuning sweep's manifest.json (or its directory) for the "
                                 "hold-out check; repeatable. Exit 3 if the check fails.")] = None,
           archive: Annotated[bool, typer.Option(
               "--archive", help="Also write DIR/results.jsonl.xz: the sweep's records, one per "
                                 "episode, compressed; `report` reads it when results.jsonl is "
                                 "absent (what a committed results directory keeps).")] = False):
    """Write report.md, table1.csv, headline.json and figures from a sweep's results."""
    from bctoolkit.experiments import report as rep

    _guard(rep.cli_report, directory, holdout or [], archive)


def _bench_dir() -> Path | None:
    """``bench/`` of the source checkout this package was imported from (never the working
    directory's: a ``bench/`` there is not this project's code), or None when installed alone."""
    root = Path(__file__).resolve().parent.parent
    d = root / "bench"
    if d.is_dir() and (root / "pyproject.toml").is_file() and (root / "bctoolkit").is_dir():
        return d
    return None


@app.command("bench")
def bench(name: Annotated[str | None, typer.Argument(
        help="Benchmark name (bench/<name>.py); all when omitted.")] = None):
    """Run benchmarks under the source checkout's bench/ (each writes bench/results/<name>.json);
    the working directory's bench/ is never used."""
    import subprocess

    d = _bench_dir()
    scripts = sorted(p for p in d.glob("*.py") if not p.name.startswith("_")) if d else []
    if not scripts:  # an installed package without its source checkout
        typer.echo("no benchmarks found (bench/*.py ships with the source checkout only).",
                   err=True)
        raise typer.Exit(2)
    if name is not None:
        scripts = [p for p in scripts if p.stem == name]
        if not scripts:
            import difflib

            valid = sorted(p.stem for p in d.glob("*.py") if not p.name.startswith("_"))
            close = difflib.get_close_matches(name, valid, n=1)
            _fail(f"unknown benchmark {name!r}; valid: {', '.join(valid)}"
                  + (f". Did you mean {close[0]!r}?" if close else ""))
    failed = []
    for p in scripts:
        typer.echo(f"== bench {p.stem}")
        rc = subprocess.call([sys.executable, str(p)], cwd=str(d.parent))
        if rc != 0:
            failed.append(p.stem)
    if failed:
        _fail(f"benchmarks failed: {', '.join(failed)}")


def main():  # pragma: no cover
    app()


if __name__ == "__main__":  # pragma: no cover
    main()
