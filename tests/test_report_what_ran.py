"""The report's "what ran" section: a pure diff of two resolved configs, and the per-method
lines under Table I against the paper-preset variant."""

from __future__ import annotations

import json

from bctoolkit.experiments.report import config_differences

PAPER = {"seed": 0, "name": "BC-IG (paper)",
         "scenario": {"geometry": {"kind": "arch"}, "hole_pose": [0.5, 0.0, 0.1],
                      "world": {"kind": "drake_iiwa", "depth_at_probe_end": True}},
         "estimator": {"kind": "smc", "beta_depth": 1.0, "mh_jump_prob": 0.0,
                       "joint_likelihood": {"kind": "joint", "p_out": 0.0}},
         "policy": {"kind": "info_gain", "top_k": 64, "candidates": {"dtheta": [-0.26, 0.0, 0.26]}},
         "budget": {"probes": 4}}


def _copy(**changes):
    d = json.loads(json.dumps(PAPER))
    for path, v in changes.items():
        node = d
        *head, last = path.split("__")
        for h in head:
            node = node[h]
        node[last] = v
    return d


def test_identical_configs_have_no_differences_and_scenario_keys_are_skipped():
    other = _copy(seed=5, name="x", scenario__hole_pose=[0.6, 0.0, 1.0],
                  scenario__geometry={"kind": "ellipse"})
    assert config_differences(PAPER, PAPER) == []
    assert config_differences(other, PAPER) == []


def test_leaf_differences_in_key_order_with_both_values():
    tuned = _copy(estimator__beta_depth=32.0, estimator__mh_jump_prob=0.2,
                  scenario__world={"kind": "drake_iiwa", "depth_at_probe_end": False},
                  policy__candidates={"dtheta": [0.0]})
    assert config_differences(tuned, PAPER) == [
        ("estimator.beta_depth", 32.0, 1.0), ("estimator.mh_jump_prob", 0.2, 0.0),
        ("policy.candidates.dtheta", [0.0], [-0.26, 0.0, 0.26]),
        ("scenario.world.depth_at_probe_end", False, True)]


def test_a_section_of_another_plugin_is_one_kind_entry():
    ukf = _copy(estimator={"kind": "manifold_ukf", "sigma_contact": 0.001},
                policy={"kind": "map", "top_k": 8})
    assert config_differences(ukf, PAPER) == [("estimator.kind", "manifold_ukf", "smc"),
                                              ("policy.kind", "map", "info_gain")]


def test_a_key_only_one_side_has_is_none_on_the_other():
    extra = _copy(budget={"probes": 4, "extra": 1})
    assert config_differences(extra, PAPER) == [("budget.extra", 1, None)]
    assert config_differences(PAPER, extra) == [("budget.extra", None, 1)]


def test_report_lists_each_methods_differences_under_the_table(tmp_path):
    from bctoolkit.experiments import report as rep

    tuned = _copy(name="BC-IG", estimator__beta_depth=32.0)
    sweep = {"resolved": {"method_configs": {"BC-IG (paper)": PAPER, "BC-IG": tuned}}}
    data = {"dir": tmp_path, "report": dict(rep.DEFAULT_REPORT), "sweep": sweep,
            "methods": ["BC-IG", "BC-IG (paper)"]}
    lines = rep.what_ran_markdown(data)
    text = "\n".join(lines)
    assert "- **BC-IG**: `estimator.beta_depth` = 32.0 (paper: 1.0)" in text
    assert "- **BC-IG (paper)**: none (the paper preset)" in text
    data["report"]["paper_variant"] = "missing"
    assert "has no `missing` variant" in "\n".join(rep.what_ran_markdown(data))
    data["sweep"] = {}
    assert "records no resolved configs" in "\n".join(rep.what_ran_markdown(data))


def test_sweep_yaml_records_one_resolved_config_per_method(tmp_path):
    """The report's source: the sweep records each method's resolved config (sweep.yaml's
    ``resolved.method_configs``, from ``method_configs`` of the expanded jobs)."""
    from pathlib import Path

    import yaml

    from bctoolkit.experiments import report as rep
    from bctoolkit.experiments.ablation import expand, load_sweep, method_configs

    root = Path(__file__).resolve().parents[1]
    (tmp_path / "presets").mkdir()
    (tmp_path / "presets" / "paper.yaml").write_text(
        (root / "configs" / "presets" / "paper.yaml").read_text())
    (tmp_path / "episode.yaml").write_text((root / "configs" / "episode.yaml").read_text())
    (tmp_path / "s.yaml").write_text(
        "name: s\nbase: episode.yaml\nvariants:\n  BC-IG: {policy: {kind: info_gain}}\n"
        "  BC-IG (paper): {preset: presets/paper.yaml, policy: {kind: info_gain}}\n"
        "  Man-UKF: {estimator: {kind: manifold_ukf}, policy: {kind: map}}\n"
        "poses: {count: 1, seed: 7}\nseeds: [100]\n")
    sweep, base_dir = load_sweep(tmp_path / "s.yaml")
    configs = method_configs(expand(sweep, base_dir))
    assert sorted(configs) == ["BC-IG", "BC-IG (paper)", "Man-UKF"]
    dumped = yaml.safe_load(yaml.safe_dump({"resolved": {"method_configs": configs}}))
    data = {"dir": tmp_path, "report": dict(rep.DEFAULT_REPORT), "sweep": dumped,
            "methods": ["BC-IG", "BC-IG (paper)", "Man-UKF"]}
    text = "\n".join(rep.what_ran_markdown(data))
    assert "`estimator.step_prior` = \"smoothed\" (paper: \"p0\")" in text
    assert "- **Man-UKF**: `estimator.kind` = \"manifold_ukf\" (paper: \"smc\")" in text


def test_sections_kept_as_written_compare_by_value():
    """A joint-likelihood section written as {kind: joint} equals one that spells out the
    defaults; only real differences remain."""
    from bctoolkit.experiments.report import with_section_defaults
    from bctoolkit.likelihoods.joint import JointLikelihood

    spelled = JointLikelihood.Config().model_dump(mode="json")
    a = {"estimator": {"kind": "smc", "joint_likelihood": {"kind": "joint"}}}
    b = {"estimator": {"kind": "smc", "joint_likelihood": dict(spelled, p_out=0.0)}}
    assert config_differences(with_section_defaults(a), with_section_defaults(b)) == [
        ("estimator.joint_likelihood.p_out", spelled["p_out"], 0.0)]
    assert len(config_differences(a, b)) > 1  # as written, every spelled-out key differs
