"""Rule calibration_images: the checkerboard target at each pose, through the rig."""

from lipphys.core.io import setup_log
from lipphys.core.procs import die_with_parent
from lipphys.synth.film import film_calibration

smk = snakemake  # noqa: F821
die_with_parent()
log = setup_log(smk.log[0])
film_calibration(smk.params.rig, smk.params.render, smk.params.calibration, smk.params.seed,
                 calibration_dir=smk.output.calibration, threads=smk.threads)
