"""Rule render: the two-view footage, its contact sheet, scene.json."""

from lipphys.core.io import load_npz, setup_log
from lipphys.core.procs import die_with_parent
from lipphys.model.model_file import load_model
from lipphys.synth.film import film

smk = snakemake  # noqa: F821
die_with_parent()  # Snakemake killed = this rule (and its workers) stop, writing nothing more
log = setup_log(smk.log[0])
film(load_npz(smk.input.truth), load_model(smk.input.mesh)["markers"], smk.params.rig,
     smk.params.render, smk.params.calibration, smk.params.fps, smk.params.seed,
     video=smk.output.video, sheet=smk.output.sheet, scene_json=smk.output.scene,
     workers=smk.threads)
