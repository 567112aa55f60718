import copy

import pytest
import yaml
from helpers import REPO

from lipphys.core.config import ConfigError, complete_config, load_schema, typed, validate_config


@pytest.mark.parametrize("path, value, match", [
    (("model", "n_train"), 150, "model.n_train"),
    (("model", "n_modes"), 140, "model.n_modes"),
    (("model", "rest_frame"), 400, "model.rest_frame"),
    (("model", "n_modes"), "ten", r"model.n_modes \(config.yaml\): 'ten' is not of type"),
    (("mesh", "nu"), 0.7, "mesh.nu"),
    (("observe", "split_column"), 5000, "observe.split_column"),
    (("seed",), -3, "seed"),
    # A float where a count belongs is refused, not truncated (jsonschema alone accepts 10.0).
    (("model", "n_modes"), 10.0, r"model.n_modes \(config.yaml\): 10.0 is not of type"),
    (("calibration", "n_poses"), 20.0, "calibration.n_poses"),
    # More modes than the data's rank (3 x 16 marker DOF), though fewer than n_train - 1.
    (("model", "n_modes"), 49, "rank <= 48"),
    (("calibration", "min_images"), 25, "calibration.min_images"),
    (("observe", "calibrate", "max_rms_px"), 0, "max_rms_px"),
    (("beyond", "splits"), {"post": ["zh", "ch"]}, r"beyond.splits.post: none of its"),
    (("beyond", "splits"), {"Bad-Name": ["f"]}, "beyond.splits"),
    (("beyond", "modes_max"), 49, "beyond.modes_max"),
    (("beyond", "noise_grid"), [0.0, 1.0], "beyond.noise_grid"),
])
def test_bad_config_values_name_the_key(config, path, value, match):
    bad = copy.deepcopy(config)
    d = bad
    for k in path[:-1]:
        d = d[k]
    d[path[-1]] = value
    with pytest.raises(ConfigError, match=match):
        validate_config(bad)


def test_unknown_key_rejected(config):
    bad = copy.deepcopy(config)
    bad["model"]["n_mode"] = 3
    with pytest.raises(ConfigError, match="n_mode"):
        validate_config(bad)


def test_command_line_values_are_typed_from_the_schema():
    # Snakemake hands nested --config values over as strings; before, only strings whose old
    # value was a number were converted, so lists and oneOf values could not be set.
    schema = load_schema()
    assert typed({"rig": {"image_size": ["1920", "1080"]}}, schema) == \
        {"rig": {"image_size": [1920, 1080]}}
    assert typed({"model": {"noise_var": "0.001"}}, schema)["model"]["noise_var"] == 0.001
    assert typed({"model": {"noise_var": "auto"}}, schema)["model"]["noise_var"] == "auto"
    assert typed({"model": {"n_modes": "8"}}, schema)["model"]["n_modes"] == 8
    assert typed({"speaker": {"utterance": ["a", "e"]}}, schema)["speaker"]["utterance"] == \
        ["a", "e"]  # strings stay strings where the schema wants them
    cfg = complete_config({"rig": {"image_size": ["1920", "1080"]},
                           "model": {"noise_var": "0.001"}}, REPO / "config.yaml")
    assert cfg["rig"]["image_size"] == [1920, 1080] and cfg["model"]["noise_var"] == 0.001
    assert cfg["model"]["n_modes"] == 10  # the rest of the section kept
    validate_config(cfg)


def test_errors_say_where_a_value_came_from():
    overrides = {"model": {"n_modes": "10.0"}}
    cfg = complete_config(overrides, REPO / "config.yaml")
    with pytest.raises(ConfigError, match=r"model.n_modes \(--config\): 10.0 is not of type"):
        validate_config(cfg, overrides=overrides)
    with open(REPO / "config.yaml") as fh:
        bad = yaml.safe_load(fh)
    bad["mesh"]["nu"] = 0.7
    with pytest.raises(ConfigError, match=r"mesh.nu \(config.yaml\)"):
        validate_config(bad, overrides=overrides)


def test_the_workflow_s_schema_is_the_package_s():
    """Snakemake's ``workflow/schemas`` holds a link to the one schema, not a copy that could
    drift from what ``lipphys.core.config`` checks."""
    from lipphys.core.config import SCHEMA

    link = REPO / "workflow/schemas/config.schema.yaml"
    assert link.is_symlink() and link.resolve() == SCHEMA.resolve()
