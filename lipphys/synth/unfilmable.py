"""A take the rig cannot film: the refusal the painter and the filming checks give a seed."""

from __future__ import annotations


class Unfilmable(ValueError):
    """This seed's speaker cannot be filmed as configured: the painter cannot put an ink
    mark where both views see it by its rules (``subject.PaintRules``), or a mark leaves a
    view or is hidden where the tracker needs it (``occlusion.check_footage``).

    A ``ValueError``, as every config problem found before rendering is; what sets it apart
    is that another seed of the same config may be filmable (a bad setting, such as an
    unknown phoneme or ``fps <= 0``, raises a plain ``ValueError``, whatever the seed)."""
