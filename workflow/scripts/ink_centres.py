"""Rule ink_centres: the visible centre of every mark's ink in both views (evaluation)."""

from lipphys.core.io import load_json, load_npz, save_npz, setup_log
from lipphys.core.procs import die_with_parent
from lipphys.evaluate.ink import ink_centres
from lipphys.model.model_file import load_model

smk = snakemake  # noqa: F821
die_with_parent()
log = setup_log(smk.log[0])
out = ink_centres(load_npz(smk.input.truth), load_json(smk.input.scene),
                  load_model(smk.input.mesh)["markers"], smk.params.render, smk.params.seed,
                  smk.params.split, smk.params.step)
save_npz(smk.output.centres, **out)
log.info("visible ink centres of %d frames; %d of %d dot views seen", len(out["frames"]),
         int((out["centres"] == out["centres"]).all(-1).sum()), out["centres"][..., 0].size)
