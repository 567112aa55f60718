"""The synthetic world's checks of a config, run at DAG parse time (before any rendering):
``validate_config(config, checks=CHECKS)``."""

from __future__ import annotations

from lipphys.model import mesh
from lipphys.synth.occlusion import filmed_performance
from lipphys.synth.speaker import PHONEMES
from lipphys.synth.unfilmable import Unfilmable


def phoneme_problems(config):
    """Unknown phonemes in the utterance or the tongue's phonemes, as messages."""
    sp = config["speaker"]
    unknown = sorted({p for p in sp["utterance"] + sp["occlusion"]["tongue_phonemes"]
                      if p not in PHONEMES})
    if unknown:
        yield (f"speaker.utterance / speaker.occlusion.tongue_phonemes: unknown phonemes "
               f"{unknown}; known: {sorted(PHONEMES)}")


def filming_problems(config):
    """Simulate the speaker (fast, no rendering) and check that the rig can film every mark.

    Yields
    ------
    str
        What ``lipphys.synth.occlusion.check_footage`` or the painter found wrong, naming
        the settings (and the seed, where the refusal is this seed's: ``Unfilmable``).
    """
    if list(phoneme_problems(config)):
        return  # the performance cannot be simulated; already reported
    m = mesh.build_mesh(**{k: config["mesh"][k] for k in
                           ("width", "height", "depth", "opening", "strip_length")})
    try:
        filmed_performance(m.nodes, m.markers, config["speaker"], config["rig"],
                           config["seed"])
    except Unfilmable as err:
        yield (f"cannot be filmed with seed {config['seed']}: {err} (where the settings are "
               f"right, another seed may be filmable)")
    except ValueError as err:
        yield f"cannot be filmed: {err}"


CHECKS = (phoneme_problems, filming_problems)
