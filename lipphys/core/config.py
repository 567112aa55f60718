"""Validation of ``config.yaml`` against its schema and across fields, before any job runs."""

from __future__ import annotations

import copy
import functools
import os
from pathlib import Path

import jsonschema
import yaml

from lipphys.core.marks import N_LIP_MARKS

SCHEMA = Path(__file__).resolve().parent / "config.schema.yaml"
#: The most modes the training displacements can carry: each is determined by the frame's
#: observed marker DOF.
MAX_MODES = 3 * N_LIP_MARKS


class ConfigError(ValueError):
    """A config value that cannot work, with the key path and what is wrong."""


def _is_integer(checker, value):
    # A YAML 10.0 is a float: a count or an index given as one is refused, not truncated.
    return isinstance(value, int) and not isinstance(value, bool)


Validator = jsonschema.validators.extend(
    jsonschema.Draft202012Validator,
    type_checker=jsonschema.Draft202012Validator.TYPE_CHECKER.redefine("integer", _is_integer))


def load_schema(path=SCHEMA):
    """The config schema (a fresh copy: callers may change it), parsed once per version of
    the file (a Snakemake start asks for it four times, 0.1 s each)."""
    st = os.stat(path)
    return copy.deepcopy(_parsed_schema(str(path), (st.st_mtime_ns, st.st_size)))


@functools.cache
def _parsed_schema(path, stamp):
    with open(path) as fh:
        return yaml.safe_load(fh)


def _accepts(schema, value):
    return Validator(schema).is_valid(value)


def typed(value, schema):
    """A command-line value with the types the schema asks for.

    Snakemake hands nested ``--config`` values over as strings (``'8'``, ``['1920',
    '1080']``); each string that the schema does not accept as a string is read as YAML, so
    the schema sees the number (or list, or bool) the user typed. Type follows the schema, not
    the value the key had before.

    Parameters
    ----------
    value : object
    schema : dict
        The schema node of ``value``.
    """
    if isinstance(value, dict):
        props = schema.get("properties", {})
        return {k: typed(v, props.get(k, {})) for k, v in value.items()}
    if isinstance(value, list):
        items = schema.get("items", {})
        return [typed(v, items) for v in value]
    if isinstance(value, str) and schema and not _accepts(schema, value):
        try:
            parsed = yaml.safe_load(value)
        except yaml.YAMLError:
            return value
        return typed(parsed, schema) if isinstance(parsed, (dict, list)) else parsed
    return value


def deep_merge(base, override):
    """``base`` with ``override`` merged in, recursively for nested dicts (new dict)."""
    out = dict(base)
    for k, v in override.items():
        old = base.get(k)
        out[k] = deep_merge(old, v) if isinstance(v, dict) and isinstance(old, dict) else v
    return out


def complete_config(overrides, defaults_path, schema=None):
    """The config file with the command line's values merged in, typed from the schema.

    ``snakemake --config 'model={n_modes: 8}'`` replaces the whole ``model`` section; merged
    over ``config.yaml`` it changes only ``n_modes``.

    Parameters
    ----------
    overrides : dict
        What ``--config`` / ``--configfile`` gave (Snakemake's ``overwrite_config``).
    defaults_path : str or Path
        ``config.yaml``.
    """
    schema = load_schema() if schema is None else schema
    with open(defaults_path) as fh:
        defaults = yaml.safe_load(fh)
    return deep_merge(defaults, typed(overrides, schema))


def _where(path, overrides):
    """Where the value at key ``path`` came from: the command line or the config file."""
    node = overrides
    for key in path:
        if isinstance(node, dict) and key in node:
            node = node[key]
        elif isinstance(node, list) and isinstance(key, int) and key < len(node):
            node = node[key]
        else:
            return "config.yaml"
        if not isinstance(node, (dict, list)):
            return "--config"
    return "--config"


def validate_config(config, schema=None, checks=(), overrides=None):
    """Check ``config`` against the schema, then across fields, then by the stages' own checks.

    Parameters
    ----------
    config : dict
    schema : dict, optional
        Defaults to the package's ``config.schema.yaml``.
    checks : sequence of callable
        Stage checks ``check(config) -> iterable of str`` (one message per problem), run
        after the schema so they can rely on its types; e.g.
        ``lipphys.synth.preflight.CHECKS`` (phonemes, and a rig that can film every mark).
    overrides : dict, optional
        The command line's values, to say where a bad value came from.

    Raises
    ------
    ConfigError
        Naming every offending key and where its value came from
        (``mesh.nu (config.yaml): 0.7 is greater than ...``).
    """
    schema = load_schema() if schema is None else schema
    overrides = overrides or {}
    errors = sorted(Validator(schema).iter_errors(config), key=lambda e: list(e.absolute_path))
    if errors:
        lines = [f"{'.'.join(map(str, e.absolute_path)) or '<top>'} "
                 f"({_where(list(e.absolute_path), overrides)}): {e.message}" for e in errors]
        raise ConfigError("the config is invalid:\n  " + "\n  ".join(lines))
    problems = list(_cross_field_problems(config))
    for check in checks:
        problems += list(check(config))
    if problems:
        src = " (with --config overrides)" if overrides else ""
        raise ConfigError(f"the config{src} is inconsistent:\n  " + "\n  ".join(problems))
    return config


def _cross_field_problems(config):
    mesh = config["mesh"]
    if mesh["E_strip"] >= mesh["E_default"]:
        yield (f"mesh.E_strip ({mesh['E_strip']}) must be below mesh.E_default "
               f"({mesh['E_default']}): the strip is the low-stiffness part")
    sp = config["speaker"]
    width = config["rig"]["image_size"][0]
    if not 0 < config["observe"]["split_column"] < width:
        yield (f"observe.split_column ({config['observe']['split_column']}) must lie inside "
               f"the frame width ({width})")
    if config["observe"]["normalize"]["reference_frame"] >= sp["n_frames"]:
        yield (f"observe.normalize.reference_frame "
               f"({config['observe']['normalize']['reference_frame']}) must be below "
               f"speaker.n_frames ({sp['n_frames']})")
    if config["observe"]["track"]["flow_window"] % 2 == 0:
        yield "observe.track.flow_window must be odd"
    mdl = config["model"]
    if mdl["n_train"] >= sp["n_frames"]:
        yield (f"model.n_train ({mdl['n_train']}) must be below speaker.n_frames "
               f"({sp['n_frames']}): the frames after it are the test set")
    if mdl["n_modes"] >= mdl["n_train"]:
        yield (f"model.n_modes ({mdl['n_modes']}) must be below model.n_train "
               f"({mdl['n_train']}): n samples have at most n - 1 modes")
    if mdl["n_modes"] > MAX_MODES:
        yield (f"model.n_modes ({mdl['n_modes']}) exceeds what the data can hold: each frame's "
               f"displacement is a linear function of its {MAX_MODES} observed marker DOF "
               f"(3 x {N_LIP_MARKS} marks), so the training set has rank <= {MAX_MODES}")
    cal = config["calibration"]
    if cal["min_images"] > cal["n_poses"]:
        yield (f"calibration.min_images ({cal['min_images']}) exceeds calibration.n_poses "
               f"({cal['n_poses']}): the target could never be found often enough")
    by = config["beyond"]
    for name, classes in by["splits"].items():
        if not any(p in sp["utterance"] for p in classes):
            yield (f"beyond.splits.{name}: none of its phonemes {list(classes)} is in "
                   f"speaker.utterance; the class would have no frames")
    if by["modes_max"] > mdl["n_train"] - 2:
        yield (f"beyond.modes_max ({by['modes_max']}) must be at most model.n_train - 2 "
               f"({mdl['n_train'] - 2}): the leave-one-out models have n_train - 1 frames")
    if mdl["rest_frame"] >= sp["n_frames"]:
        yield (f"model.rest_frame ({mdl['rest_frame']}) must be below speaker.n_frames "
               f"({sp['n_frames']})")


