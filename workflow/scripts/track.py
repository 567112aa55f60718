"""Rule track: normalized-correlation tracking of the 17 marks in both views."""

from lipphys.core.io import load_json, save_npz, setup_log
from lipphys.core.marks import VIEWS
from lipphys.core.video import read_video
from lipphys.model.model_file import load_model
from lipphys.observe.corrections import read_corrections
from lipphys.observe.status import STATUS_NAMES
from lipphys.observe.track import track_footage

smk = snakemake  # noqa: F821
log = setup_log(smk.log[0])
frames = read_video(smk.input.video, smk.params.n_frames)
H, W = frames.shape[1:]
corrections = [fix for path in smk.input.corrections
               for fix in read_corrections(path, len(frames), W, H, smk.params.split)]
model = load_model(smk.input.mesh)


def progress(view, t):
    if t % 25 == 0 or t == len(frames) - 1:
        log.info("tracking %s view: frame %d/%d", VIEWS[view], t, len(frames) - 1)


tracks = track_footage(frames, smk.params.split, smk.params.track,
                       model["nodes"][model["markers"]], corrections, progress,
                       cameras=load_json(smk.input.cameras),
                       max_gap_mm=smk.params.max_gap_mm, workers=smk.threads)
save_npz(smk.output.tracks, **tracks)
for code, name in STATUS_NAMES.items():
    log.info("%-18s %d point-frames", name, int((tracks["status"] == code).sum()))
