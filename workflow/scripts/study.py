"""Rule study: every point of the study collected into one table and one figure per key."""

from pathlib import Path

from lipphys.core.io import load_json, save_json, setup_log
from lipphys.evaluate.claims import judge_claims
from lipphys.evaluate.study import study_rows, targets_across_seeds, write_rows
from lipphys.paper.figures import fig_sweep

smk = snakemake  # noqa: F821
log = setup_log(smk.log[0])
metrics = [load_json(p) for p in smk.input.metrics]
rows = study_rows(smk.params.points, metrics, [load_json(p) for p in smk.input.diagnostics])
write_rows(smk.output.table, rows)
seed_ids = [i for i, r in enumerate(rows) if r["key"] == "seed"]
seeds = [rows[i] for i in seed_ids]
write_rows(smk.output.by_seed, seeds, list(rows[0]) if rows else None)
save_json(smk.output.claims, judge_claims(seeds, per_frame=[metrics[i]["table1_per_frame"]
                                                            for i in seed_ids]))
save_json(smk.output.targets, targets_across_seeds(seeds))
out = Path(smk.output.figures)
out.mkdir(parents=True, exist_ok=True)
for key in sorted({r["key"] for r in rows}):
    fig_sweep([r for r in rows if r["key"] == key], key, out / f"sweep_{key}.png")
log.info("study: %d points, keys %s", len(rows), sorted({r["key"] for r in rows}))
