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
        preset: Annotated[Path | None, typer.Option(
            "--preset", help="Preset YAML layered over CONFIG before --set, e.g. "
                             "configs/presets/paper.yaml (the paper as written).")] = None,
        ):
    """Run one episode (vision phase, probing, insertion) and write its results and recording.

    Override budgets with e.g. --set budget.probes=5 --set vision.frames=2
    --set estimator.num_particles=500 --set seed=3 --set 'scenario.hole_pose=[0.55, 0.0, 0.3]'.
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
    _guard(load_config, EpisodeConfig, config, overrides)  # fail fast, with a readable message
    from bctoolkit.experiments import episode

    _guard(episode.cli_run, config, overrides, out, force)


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
        help="Sweep directory holding results.jsonl.")]):
    """Write report.md, table1.csv, headline.json and figures from a sweep's results."""
    from bctoolkit.experiments import report as rep

    _guard(rep.cli_report, directory)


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
