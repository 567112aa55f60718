"""Rule normalize: head-pose normalization into the model's coordinate frame."""

from lipphys.core.io import load_npz, require_shape, save_npz, setup_log
from lipphys.core.marks import N_POINTS
from lipphys.model.model_file import load_model
from lipphys.observe.normalize import normalize

smk = snakemake  # noqa: F821
log = setup_log(smk.log[0])
points = load_npz(smk.input.points, required=("xyz",))
n = smk.params.n_frames
require_shape(points["xyz"], (n, N_POINTS, 3),
              f"{smk.input.points}: xyz (speaker.n_frames = {n}; rerun triangulate)")
model = load_model(smk.input.mesh)
out = normalize(points["xyz"], model["nodes"][model["markers"]], model["upper_outer"],
                model["lower_outer"], up=smk.params.cfg["up"],
                reference_frame=smk.params.cfg["reference_frame"],
                interpolate_pose=smk.params.cfg["interpolate_pose"],
                completion_max_rank=smk.params.cfg["completion_max_rank"])
save_npz(smk.output.normalized, **out)
log.info("head pose interpolated in %d frames; lip planes from the outer marks completed at "
         "rank %d (0: each frame's own)", int(out["pose_interpolated"].sum()),
         int(out["completion_rank"]))
log.info("normalized %d frames; model fit to frame %d: scale %s mm/unit, rms %.3f mm",
         int(out["valid"].sum()), smk.params.cfg["reference_frame"],
         out["fit_scale"].round(2).tolist(), float(out["fit_rms"]))
