"""A study's points collected into one table: Table 1 and the observation chain's figures
for every seed or swept value."""

from __future__ import annotations

import csv

from lipphys.evaluate.table1 import CASES

#: Observation-chain figures reported per point: (column, path in diagnostics.json).
DIAGNOSTICS = (
    ("tracking_rms_direct_px", ("tracking", "direct", "rms_px")),
    ("tracking_rms_mirror_px", ("tracking", "mirror", "rms_px")),
    ("tracking_worst_direct_px", ("tracking", "direct", "worst_px")),
    ("tracking_worst_mirror_px", ("tracking", "mirror", "worst_px")),
    ("unflagged_over_2px_direct", ("tracking", "direct", "unflagged_over_2px")),
    ("unflagged_over_2px_mirror", ("tracking", "mirror", "unflagged_over_2px")),
    ("ink_offset_rms_direct_px", ("tracking_vs_ink", "direct", "ink_offset_rms_px")),
    ("ink_offset_rms_mirror_px", ("tracking_vs_ink", "mirror", "ink_offset_rms_px")),
    ("tracking_vs_ink_rms_direct_px", ("tracking_vs_ink", "direct", "vs_ink_rms_px")),
    ("tracking_vs_ink_rms_mirror_px", ("tracking_vs_ink", "mirror", "vs_ink_rms_px")),
    ("focal_error_percent", ("calibration", "focal_error_percent")),
    ("triangulation_rms_mm", ("triangulation", "rms_error_mm")),
    ("triangulated_fraction", ("triangulation", "triangulated_fraction")),
)


def _get(d, path):
    for key in path:
        d = d[key]
    return d


def study_rows(points, metrics, diagnostics):
    """One row per point.

    Parameters
    ----------
    points : list of str
        Point names (``seed-7``, ``model.n_modes=5``).
    metrics, diagnostics : list of dict
        Each point's ``metrics.json`` and ``diagnostics.json``, in ``points`` order.

    Returns
    -------
    list of dict
        ``point``, ``key`` and ``value`` (the seed for a seed point), the variance
        explained, Table 1 (``{case}_{modes|full}``, ``truth_{case}_{modes|full}`` and, as
        the mean distance in mm from the reconstructed lip ring to the true lip surface,
        ``surface_{case}_{modes|full}``), the deformation's own distance from the true lips
        (``deformation_surface_mm``) and the observation figures of ``DIAGNOSTICS``.
    """
    rows = []
    for name, m, d in zip(points, metrics, diagnostics, strict=True):
        key, value = ("seed", name.split("-", 1)[1]) if name.startswith("seed-") else \
            name.split("=", 1)
        row = {"point": name, "key": key, "value": value,
               "variance_explained": m["variance_explained"]}
        for case in CASES:
            for kind in ("modes", "full"):
                row[f"{case}_{kind}"] = m["table1"][case][kind]
                row[f"truth_{case}_{kind}"] = m["table1_vs_truth"][case][kind]
                row[f"surface_{case}_{kind}"] = m["table1_surface_mm"][case][kind]
        row["deformation_surface_mm"] = m["deformation_surface_mm"]
        for column, path in DIAGNOSTICS:
            row[column] = _get(d, path)
        rows.append(row)
    return rows


def write_rows(path, rows, columns=None):
    """Rows as CSV (numbers with 6 significant digits); a header even with no rows."""
    columns = columns or (list(rows[0]) if rows else ["point", "key", "value"])
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=columns, lineterminator="\n")
        w.writeheader()
        for row in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
