import subprocess
import sys

from typer.testing import CliRunner

from bctoolkit.cli import app

runner = CliRunner()
HEAVY = ("pydrake", "gtsam", "open3d", "moderngl", "ray")


def test_help_and_subcommand_help():
    r = runner.invoke(app, ["--help"])
    assert r.exit_code == 0
    for cmd in ("list", "run", "ablate", "report", "bench"):
        assert cmd in r.output
        rc = runner.invoke(app, [cmd, "--help"])
        assert rc.exit_code == 0, (cmd, rc.output)
    assert "--set" in runner.invoke(app, ["run", "--help"]).output


def test_list_prints_every_kind():
    r = runner.invoke(app, ["list"])
    assert r.exit_code == 0, r.output
    for kind in ("estimator:", "likelihood:", "renderer:", "contact_model:", "policy:", "geometry:",
                 "adapter:", "executor:"):
        assert kind in r.output
    bad = runner.invoke(app, ["list", "estimatr"])
    assert bad.exit_code == 1 and "Did you mean 'estimator'" in bad.output
    assert "Traceback" not in bad.output


def test_unknown_plugin_in_config_is_a_clean_error(tmp_path):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("estimator: {kind: smcc}\n")
    r = runner.invoke(app, ["run", str(cfg)])
    assert r.exit_code == 1
    assert "unknown estimator 'smcc'" in r.output and "valid estimator names" in r.output
    assert "Traceback" not in r.output
    r = runner.invoke(app, ["run", str(cfg), "--set", "budget.probes=-3"])
    assert r.exit_code == 1 and "budget.probes" in r.output


def test_bad_yaml_and_missing_file_are_clean_errors(tmp_path):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("seed: [1\n")
    r = runner.invoke(app, ["run", str(cfg)])
    assert r.exit_code == 1 and "invalid YAML" in r.output and "Traceback" not in r.output
    r = runner.invoke(app, ["run", str(tmp_path / "nope.yaml")])
    assert r.exit_code == 1 and "does not exist" in r.output


def test_cli_import_and_list_stay_light():
    code = ("import sys; from typer.testing import CliRunner; from bctoolkit.cli import app; "
            "r = CliRunner().invoke(app, ['list']); assert r.exit_code == 0, r.output; "
            f"print([m for m in {HEAVY!r} if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]", f"heavy modules imported by `bctoolkit list`: {out}"


def test_bench_unknown_name():
    r = runner.invoke(app, ["bench", "no_such_bench"])
    assert r.exit_code in (1, 2) and "Traceback" not in r.output
