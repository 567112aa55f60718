# The synthetic experiment (paper section 3's footage): speaker, camera-mirror rig, video.

rule speaker:
    input:
        mesh="results/model/initial_mesh.npz",
    output:
        truth="results/synth/truth.npz",
    log:
        "results/logs/speaker.log",
    params:
        speaker=config["speaker"],
        rig=config["rig"],
        seed=config["seed"],
    script:
        "../scripts/speaker.py"


rule render:
    input:
        mesh="results/model/initial_mesh.npz",
        truth="results/synth/truth.npz",
    output:
        video="results/synth/footage.avi",
        sheet="results/synth/contact_sheet.png",
        calibration=directory("results/synth/calibration"),
        scene="results/synth/scene.json",
    log:
        "results/logs/render.log",
    benchmark:
        "results/benchmarks/render.tsv"
    threads: 2
    params:
        rig=config["rig"],
        render=config["render"],
        calibration=config["calibration"],
        fps=config["speaker"]["fps"],
        seed=config["seed"],
    script:
        "../scripts/render.py"
