# What the paper's authors did to their footage (section 3). Blind to ground truth: these
# rules read pixels, the calibration target's known geometry and the model, never truth.npz
# or scene.json.

rule calibrate:
    input:
        images="results/synth/calibration",
    output:
        cameras="results/observe/cameras.json",
    log:
        "results/logs/calibrate.log",
    benchmark:
        "results/benchmarks/calibrate.tsv"
    params:
        pattern=config["calibration"]["inner_corners"],
        square=config["calibration"]["square_mm"],
        split=config["observe"]["split_column"],
        corner_window=config["observe"]["calibrate"]["corner_window_px"],
    script:
        "../scripts/calibrate.py"


rule track:
    input:
        video="results/synth/footage.avi",
        mesh="results/model/initial_mesh.npz",
    output:
        tracks="results/observe/tracks.npz",
    log:
        "results/logs/track.log",
    benchmark:
        "results/benchmarks/track.tsv"
    params:
        track=config["observe"]["track"],
        split=config["observe"]["split_column"],
        corrections=config["observe"]["corrections"],
        n_frames=config["speaker"]["n_frames"],
    script:
        "../scripts/track.py"


rule triangulate:
    input:
        tracks="results/observe/tracks.npz",
        cameras="results/observe/cameras.json",
    output:
        points="results/observe/points3d.npz",
    log:
        "results/logs/triangulate.log",
    params:
        cfg=config["observe"]["triangulate"],
    script:
        "../scripts/triangulate.py"


rule normalize:
    input:
        points="results/observe/points3d.npz",
        mesh="results/model/initial_mesh.npz",
    output:
        normalized="results/observe/normalized.npz",
    log:
        "results/logs/normalize.log",
    params:
        cfg=config["observe"]["normalize"],
    script:
        "../scripts/normalize.py"


rule diagnostics:
    # Evaluation side: compares every observation stage with the synthetic ground truth.
    input:
        truth="results/synth/truth.npz",
        scene="results/synth/scene.json",
        tracks="results/observe/tracks.npz",
        cameras="results/observe/cameras.json",
        points="results/observe/points3d.npz",
        normalized="results/observe/normalized.npz",
        mesh="results/model/initial_mesh.npz",
    output:
        json="results/observe/diagnostics.json",
    log:
        "results/logs/diagnostics.log",
    script:
        "../scripts/diagnostics.py"
